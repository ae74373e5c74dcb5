"""The stages of the workstation as functions of a configuration: each
``*_main(config) -> exit code`` does the work of one ``klfd`` sub-command.

``klfd run`` (``workstation.chain``) calls these functions with
configurations it builds; each command-line module (``workstation.cli``)
builds the same configuration from its arguments
(``workstation.config_options``) and calls the same function. The command
that reproduces a stage is derived from its configuration
(:func:`workstation.config_options.command_line`).

- :mod:`.teach_stage`: ``klfd teach``, a scripted teaching session;
- :mod:`.learn_stage`: ``klfd learn``, SPD and GMM+GMR from a session;
- :mod:`.evaluate_stage`: ``klfd evaluate``, the skills replayed and measured;
- :mod:`.letters_stage`: ``klfd letters``, the 2D letters experiment.
"""
