"""Exception classes of regfb.

Each subclasses a built-in exception so that callers can catch either the specific regfb
class or the built-in one (the python-control convention).
"""

from __future__ import annotations

__all__ = ["RegfbError", "SpecError", "ExpressionError", "GenerationError", "CheckFailed"]


class RegfbError(Exception):
    """Base class of every error raised by regfb."""


class SpecError(RegfbError, ValueError):
    """A spec file is malformed or violates a constraint of the paper.

    Parameters
    ----------
    message : str
        What was expected and what was found.
    file : str, optional
        Path of the spec file.
    line : int, optional
        1-based line of the offending node in the file.
    key : str, optional
        Key path of the offending node, e.g. ``regions.desired.external[0].kappa``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        key: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.key = key
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """Return the error as ``file:line: key: message`` (parts that are unknown are left out)."""
        where = ""
        if self.file is not None:
            where = self.file
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        key = f"{self.key}: " if self.key else ""
        return f"{where}{key}{self.message}"


class ExpressionError(SpecError):
    """A spec expression uses a token outside the whitelist or does not parse."""


class GenerationError(RegfbError, RuntimeError):
    """Code generation or compilation of generated code failed."""


class CheckFailed(RegfbError, AssertionError):
    """A verification check (``--check``, ``verify``) found a difference."""
