"""The ``klfd`` command line. :mod:`workstation.cli.main` dispatches to one
module per sub-command (``run``, ``teach``, ``daemon``, ``demo``, ``learn``,
``evaluate``, ``letters``, ``view``, ``inspect``); each exposes ``HELP``,
``configure(parser)`` and ``run(args)`` and imports the heavier layers
(``recorder``, ``evaluation``, ``viewer_blueprints``) only inside its ``run``
function, so the entry point stays free of pybullet, rerun and mcap.
:mod:`.learning_options` applies the learning options of ``learn`` and
``letters`` to their domain's preset (``workstation.presets``)."""
