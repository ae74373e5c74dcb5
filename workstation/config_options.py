"""Command-line options built from configuration dataclasses, and the
command line that reproduces a configuration.

A configuration field is written once; its option follows from it:

- a stage's configuration (``workstation.stages``) marks each option field
  with :func:`option` (help text, and where the option differs from the
  field's name: its flag, positional, choices);
- ``klfd.LearningConfig`` gives each field a ``help`` in its field metadata
  (the learning library names its own parameters, never a flag), and every
  field becomes the option ``--field-name`` (underscores as hyphens) that
  replaces that field of the domain's preset (:func:`add_overrides`,
  :func:`apply_overrides`).

Values on the command line: numbers and words as usual; ``none`` for a
field that may be None; a comma-separated list for a tuple field;
``--name`` / ``--no-name`` for a true-or-false learning field.

:func:`command_line` turns a configuration back into the arguments that
reproduce it (the stage commands ``klfd run`` shows in its report): the
positional fields, every option whose value is not the field's default (or
marked ``always``), and the learning fields that differ from the preset.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from pathlib import Path

from klfd.errors import ParameterError, UserError

NONE_WORD = "none"
"""How a None value of a field that may be None is written on the command line."""


def option(default=dataclasses.MISSING, *, help: str, flag: str | None = None,  # noqa: A002 - argparse's name
           positional: bool = False,
           choices=None, metavar: str | None = None, always: bool = False, repeatable: bool = False):
    """A dataclass field that is also a command-line option.

    ``flag``: the option's name (default ``--field-name``); ``positional``:
    an argument without a flag (optional when the field has a default);
    ``always``: :func:`command_line` writes it even at its default (seeds);
    ``repeatable``: the option may be given more than once, the field (a
    ``tuple[str, ...] | None``) holds every value in order."""
    metadata = {"help": help, "flag": flag, "positional": positional, "choices": choices, "metavar": metavar,
                "always": always, "repeatable": repeatable}
    return dataclasses.field(default=default, metadata=metadata)


def flag_of(field: dataclasses.Field) -> str:
    """The option of a field: its metadata's ``flag``, else ``--`` and its name with hyphens."""
    return field.metadata.get("flag") or "--" + field.name.replace("_", "-")


def _option_fields(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if "help" in f.metadata]


def _value_type(hint) -> tuple[object, bool]:
    """(the type a value is parsed as, whether None is allowed) of a field's type hint."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(hint) if a is not type(None)]
        inner, _ = _value_type(members[0]) if len(members) == 1 else (str, False)
        return inner, len(members) < len(typing.get_args(hint))
    return hint, False


def _parser_of(name: str, hint):
    """A function from the option's text to the field's value (argparse ``type``)."""
    base, nullable = _value_type(hint)
    if typing.get_origin(base) is tuple:
        item = typing.get_args(base)[0]

        def convert(text: str):
            return tuple(item(part) for part in text.split(",") if part.strip())
    elif base in (int, float, str, Path):
        convert = base
    else:
        raise TypeError(f"{name}: no command-line form for a field of type {hint!r}")

    def parse(text: str):
        if nullable and text.strip().lower() == NONE_WORD:
            return None
        try:
            return convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {_describe(base, nullable)}, got {text!r}") from None

    parse.__name__ = getattr(base, "__name__", "value")
    return parse


def _describe(base, nullable: bool) -> str:
    words = {int: "an integer", float: "a number", str: "a word", Path: "a path"}
    text = "comma-separated numbers" if typing.get_origin(base) is tuple else words.get(base, "a value")
    return text + (f" or {NONE_WORD}" if nullable else "")


def _metavar(hint) -> str | None:
    base, _ = _value_type(hint)
    if typing.get_origin(base) is tuple:
        return "X,X,..."
    return {int: "N", float: "X"}.get(base)


def _is_bool(hint) -> bool:
    return _value_type(hint)[0] is bool


def add_options(parser: argparse.ArgumentParser, cls) -> None:
    """An argument per :func:`option` field of the dataclass ``cls``, with the field's default."""
    hints = typing.get_type_hints(cls)
    for field in _option_fields(cls):
        meta, hint = field.metadata, hints[field.name]
        default = None if field.default is dataclasses.MISSING else field.default
        shown = ("" if default is None or default is False or "(default" in meta["help"]
                 else f" (default {_text(default)})")
        if _is_bool(hint):
            parser.add_argument(flag_of(field), dest=field.name, action="store_true", help=meta["help"])
            continue
        if meta.get("repeatable"):
            parser.add_argument(flag_of(field), dest=field.name, action="append", default=None, type=str,
                                metavar=meta["metavar"], help=meta["help"] + " (repeatable)")
            continue
        kwargs = dict(type=_parser_of(field.name, hint), choices=meta["choices"], metavar=meta["metavar"],
                      help=meta["help"] + shown)
        if meta["positional"]:
            if field.default is not dataclasses.MISSING:
                kwargs.update(nargs="?", default=default)
            parser.add_argument(field.name, **kwargs)
        else:
            parser.add_argument(flag_of(field), dest=field.name, default=default,
                                required=field.default is dataclasses.MISSING, **kwargs)


def config_from(cls, args: argparse.Namespace, **values):
    """``cls`` from the parsed :func:`add_options` arguments, with ``values`` for the other fields."""
    given = {field.name: getattr(args, field.name) for field in _option_fields(cls)}
    for field in _option_fields(cls):
        if field.metadata.get("repeatable") and given[field.name] is not None:
            given[field.name] = tuple(given[field.name])
    return cls(**given, **values)


def add_overrides(parser: argparse.ArgumentParser, cls, presets: dict[str, object], skip=()) -> None:
    """An option per field of ``cls`` (``klfd.LearningConfig``) that replaces
    that field of the preset; not given, the preset's value stays. The help
    shows each preset's value (``presets``: label -> instance)."""
    group = parser.add_argument_group("learning parameters (klfd.LearningConfig; each replaces the preset's value)")
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        if field.name in skip or "help" not in field.metadata:
            continue
        values = {label: getattr(preset, field.name) for label, preset in presets.items()}
        if len(set(map(repr, values.values()))) == 1:
            default = _text(next(iter(values.values())))
        else:
            default = ", ".join(f"{label} {_text(value)}" for label, value in values.items())
        help_text = f"{field.metadata['help']} (default {default})"
        if _is_bool(hints[field.name]):
            group.add_argument(flag_of(field), dest=field.name, action=argparse.BooleanOptionalAction,
                               default=argparse.SUPPRESS, help=help_text)
        else:
            group.add_argument(flag_of(field), dest=field.name, type=_parser_of(field.name, hints[field.name]),
                               default=argparse.SUPPRESS, choices=field.metadata.get("choices"),
                               metavar=field.metadata.get("metavar") or _metavar(hints[field.name]), help=help_text)


def apply_overrides(preset, args: argparse.Namespace, skip=()):
    """``preset`` with each field given by :func:`add_overrides`' options
    replaced, in field order; a value the configuration rejects raises
    :class:`UserError` ``"--option: <the check's message>"``."""
    config = preset
    for field in dataclasses.fields(preset):
        if field.name in skip or not hasattr(args, field.name):
            continue
        try:
            config = config.replace(**{field.name: getattr(args, field.name)})
        except ValueError as error:
            raise UserError(f"{flag_of(field)}: {error}") from None
    return config


def override_arguments(config, preset) -> list[str]:
    """The :func:`add_overrides` options that turn ``preset`` into ``config``."""
    hints = typing.get_type_hints(type(config))
    arguments: list[str] = []
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if value == getattr(preset, field.name):
            continue
        if _is_bool(hints[field.name]):
            arguments.append(flag_of(field) if value else "--no-" + flag_of(field)[2:])
        else:
            arguments += [flag_of(field), _text(value)]
    return arguments


def _text(value) -> str:
    if value is None:
        return NONE_WORD
    if isinstance(value, tuple):
        return ",".join(_text(v) for v in value)
    return str(value)


def command_line(command: str, config) -> list[str]:
    """The ``klfd`` arguments that reproduce ``config`` of the sub-command
    ``command``: positional fields, then options not at their default (or
    marked ``always``), then learning overrides: a field with metadata
    ``overrides_of`` names the method giving the preset it is compared with."""
    arguments = [command]
    fields = dataclasses.fields(config)
    for field in fields:
        if field.metadata.get("positional"):
            value = getattr(config, field.name)
            if value != field.default:
                arguments.append(_text(value))
    for field in fields:
        meta, value = field.metadata, getattr(config, field.name)
        if "help" not in meta or meta.get("positional"):
            continue
        if value == field.default and not meta.get("always"):
            continue
        if isinstance(value, bool):
            if value:
                arguments.append(flag_of(field))
        elif meta.get("repeatable") and value is not None:
            for item in value:
                arguments += [flag_of(field), str(item)]
        else:
            arguments += [flag_of(field), _text(value)]
    for field in fields:
        if "overrides_of" in field.metadata and getattr(config, field.name) is not None:
            preset = getattr(config, field.metadata["overrides_of"])()
            arguments += override_arguments(getattr(config, field.name), preset)
    return arguments


def translated(error: ParameterError, flags: dict[str, str] | None = None) -> UserError:
    """``error`` of a function's parameter as the user's option: ``flags``
    maps a parameter to its option where the name differs, else
    ``--parameter-name``."""
    flag = (flags or {}).get(error.parameter) or "--" + error.parameter.replace("_", "-")
    return UserError(f"{flag}: {error.message}")
