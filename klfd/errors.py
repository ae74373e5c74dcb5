"""Errors a user can cause (bad file, bad argument, bad session). The command
line prints them as one line and exits non-zero."""


class UserError(Exception):
    """A problem with the user's input; the message names the file, field or
    command and what was expected."""


class ModelFormatError(UserError, ValueError):
    """A saved model file is malformed or of an unknown version."""


class ParameterError(UserError, ValueError):
    """A bad value of one parameter of a function, named as that function
    names it (``parameter``, e.g. ``"idle_timeout"``); ``str()`` is
    ``"<parameter>: <message>"``. The command line translates the parameter
    to the option the user typed (``workstation.cli.main``)."""

    def __init__(self, parameter: str, message: str) -> None:
        super().__init__(f"{parameter}: {message}")
        self.parameter = parameter
        self.message = message
