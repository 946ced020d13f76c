"""Errors truckcool raises for bad input.

Every user-facing problem (a malformed file, an unknown key, a non-physical value) is a
:class:`InputError`. Its message is one line that names what is wrong and where; the CLI prints
it and exits with status 2, without a traceback.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad user input: a file, a parameter, an option. The message is one line."""

    def __init__(self, message: str, *, path: str | Path | None = None, line: int | None = None):
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(where + " ".join(str(message).split()))
        self.path = path
        self.line = line
