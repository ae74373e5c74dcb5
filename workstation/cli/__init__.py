"""The ``klfd`` command line. ``workstation.cli.main`` dispatches to one module per
sub-command; each module imports the heavier layers (``recorder``,
``evaluation``, ``viewer_blueprints``) only inside its ``run`` function, so
``import klfd`` stays free of pybullet, rerun and mcap."""
