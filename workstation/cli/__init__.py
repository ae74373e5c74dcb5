"""The ``klfd`` command line. :mod:`workstation.cli.main` dispatches to one
module per sub-command (``run``, ``teach``, ``daemon``, ``demo``, ``learn``,
``evaluate``, ``letters``, ``view``, ``inspect``); each exposes ``HELP``,
``configure(parser)`` and ``run(args)`` and imports the heavier layers
(``recorder``, ``evaluation``, ``viewer_blueprints``) only inside its
functions, so the entry point stays free of pybullet, rerun and mcap. The
stage commands (``teach``, ``learn``, ``evaluate``, ``letters``) only build
their stage's configuration from the arguments
(``workstation.config_options``) and call its function
(``workstation.stages``), the one ``klfd run`` calls."""
