"""The application: the ``klfd`` command line and the stage runners.

- :mod:`workstation.cli`: the ``klfd`` command, one module per sub-command;
- :mod:`.presets`: the learning configuration of each domain (robot, letters);
- :mod:`.learn_session`: the robot learn stage (read a session, learn SPD and
  GMM+GMR, save, log ``learn.rrd``);
- :mod:`.chain` and :mod:`.ledger`: ``klfd run``, the whole chain (teach →
  learn → evaluate, plus the letters experiment), resumable stage by stage;
- :mod:`.report`: the run's ``report.md`` and ``report.html``;
- :mod:`workstation.letters`: the letters experiment runner, figures, result
  tables and summaries, and the collection page server.
"""
