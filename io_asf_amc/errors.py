"""The one exception of the format layer."""

from __future__ import annotations

import warnings


class AcclaimFormatError(Exception):
    """A file that is not valid ASF/AMC.

    Carries the file name, the 1-based line number, the offending text and
    what was expected, so that a user can open the file and fix it.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        line: int | None = None,
        text: str | None = None,
        expected: str | None = None,
    ):
        self.message = message
        self.path = path
        self.line = line
        self.text = text
        self.expected = expected
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.path or "<string>"
        if self.line is not None:
            where += f", line {self.line}"
        s = f"{where}: {self.message}"
        if self.text is not None:
            shown = self.text if len(self.text) <= 80 else self.text[:77] + "..."
            s += f" (found {shown!r})"
        if self.expected:
            s += f"; expected {self.expected}"
        return s


class AcclaimFormatWarning(UserWarning):
    """Something odd but recoverable (an unknown section, a frame that omits a bone).

    Issued with :func:`warnings.warn`; the message names the file and line.
    Callers that want to show them (the Blender operator) collect them with
    ``warnings.catch_warnings(record=True)``.
    """


def warn_format(message: str, *, path: str | None = None, line: int | None = None) -> None:
    """Issue an :class:`AcclaimFormatWarning` naming file and line."""
    where = path or "<string>"
    if line is not None:
        where += f", line {line}"
    warnings.warn(f"{where}: {message}", AcclaimFormatWarning, stacklevel=3)
