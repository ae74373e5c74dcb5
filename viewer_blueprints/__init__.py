"""Rerun logging of every stage (teach, learn, evaluate) and the blueprint that
shows it; ``klfd view``.

Recordings (one ``.rrd`` per stage, blueprints ``.rbl`` beside it,
:mod:`.recording_files`):

- ``teach.rrd``: live while a session is taught, ``sim_time`` timeline
  (:mod:`.teaching_recording`, blueprint :mod:`.teaching_view`);
- ``learn.rrd``: every learning stage of one skill on the ``time``,
  ``iteration`` and ``alignment_step`` timelines (:mod:`.learning_recording`
  with :mod:`.log_trajectories`, :mod:`.log_conversion`,
  :mod:`.log_alignment`, :mod:`.log_clusters`; entity table in
  :mod:`.learning_layout`; blueprints per view in :mod:`.learning_views`),
  written by ``klfd learn`` (:mod:`workstation.learn_session`) and, for
  letters, by :mod:`.letters_log`;
- ``evaluate.rrd``: evaluation trials (:mod:`.evaluate_log`).

Shared pieces: the robot from its URDF (:mod:`.robot_model`), geometry for
display (:mod:`.display_geometry`), reading files back (:mod:`.rrd_contents`)
and starting a viewer on 127.0.0.1 (:mod:`.viewer_process`).

Everything over time is sent as columns (``send_columns``), never row by row
(30–400× faster than a ``log`` per row, ``docs/rerun-mcap.md``).
"""
