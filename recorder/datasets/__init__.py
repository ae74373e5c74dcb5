"""Recorded sessions as the learning ecosystem's datasets, and back
(``docs/datasets.md``).

- :mod:`.episode_frames`: one recorded demonstration as per-frame arrays
  (the state, action and feature definitions every export shares);
- :mod:`.lerobot_writer`: a LeRobot dataset v3.0 directory
  (``klfd export DIR --format lerobot``), with :mod:`.camera_frames` for the
  optional rendered camera videos;
- :mod:`.robomimic_writer`: a robomimic HDF5 file (``--format robomimic``);
- :mod:`.lerobot_reader`: a LeRobot v3.0 dataset read back into
  ``klfd.Demonstration`` objects the way the session reader makes them
  (``klfd learn DATASET``);
- :mod:`.output_paths`: the exports' refusal of existing outputs and their
  write-then-rename.

Here in ``recorder`` because the exports read recordings
(``recorder.files.session_reader``) and render the scene with pybullet
(``recorder.world``); nothing here needs the evaluation or the viewer.
"""
