"""Errors a user can cause (bad file, bad argument, bad session). The command
line prints them as one line and exits non-zero."""


class UserError(Exception):
    """A problem with the user's input; the message names the file, field or
    command and what was expected."""


class ModelFormatError(UserError, ValueError):
    """A saved model file is malformed or of an unknown version."""
