"""The one exception of the format layer."""

from __future__ import annotations


class AcclaimFormatError(Exception):
    """A file that is not valid ASF/AMC.

    Carries the file name, the 1-based line number, the offending text and
    what was expected, so that a user can open the file and fix it.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 text: str | None = None, expected: str | None = None):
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
