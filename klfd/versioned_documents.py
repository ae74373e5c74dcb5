"""The header every file format of the project starts with: a JSON object
``{"format": NAME, "version": N, ...}``. One check serves models (SPD,
GMM+GMR) and collected letter demonstrations, so every reader words a wrong
format or an unknown version the same way."""

from __future__ import annotations

from klfd.errors import ModelFormatError


def check_header(document, source: str, expected_format: str, expected_version: int,
                 error: type[Exception] = ModelFormatError) -> dict:
    """Return ``document`` if it is a JSON object of ``expected_format`` at
    ``expected_version``; otherwise raise ``error`` with a message that starts
    with ``source`` (the file name) and names the field."""
    if not isinstance(document, dict):
        raise error(f"{source}: expected a JSON object at the top level, got {type(document).__name__}")
    if document.get("format") != expected_format:
        raise error(f"{source}: field 'format': expected {expected_format!r}, got {document.get('format')!r}")
    if document.get("version") != expected_version:
        raise error(f"{source}: field 'version': unknown version {document.get('version')!r} "
                    f"(this reader knows {expected_version})")
    return document
