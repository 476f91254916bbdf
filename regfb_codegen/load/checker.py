"""The checker: validation helpers that raise one located error per problem.

:class:`Checker` knows the file and the line of every key path (from
:mod:`regfb_codegen.load.yaml_lines`); each helper checks one value (a mapping with its keys, a
list and its length, a bounded number, an integer, a vector, a choice, free text) and raises a
:class:`~regfb_codegen.errors.SpecError` naming the file, the line, the key path, what was
expected and what was found (docs/spec.md, General rules).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from regfb_codegen.core.escape import describe_char, unsafe_char
from regfb_codegen.core.expr import constant_value
from regfb_codegen.core.limits import LIMITS_DOC, MAX_ABS_NUMBER
from regfb_codegen.errors import ExpressionError, SpecError
from regfb_codegen.load.messages import child, condition, count, describe, did_you_mean, fmt
from regfb_codegen.spec.types import nearest_line

__all__ = ["Checker"]


class Checker:
    """Validation helpers that raise one located :class:`SpecError` per problem."""

    def __init__(self, file: str, lines: dict[str, int], root_line: int) -> None:
        self.file = file
        self.lines = lines
        self.root_line = root_line

    # -- location -------------------------------------------------------------------------
    def line(self, path: str) -> int:
        """Line of ``path`` or of its nearest enclosing key (the document start for the root)."""
        found = nearest_line(self.lines, path)
        return self.root_line if found is None else found

    def error(self, path: str, message: str) -> SpecError:
        """The :class:`SpecError` ``message`` located at ``path`` (for the caller to raise)."""
        return SpecError(message, file=self.file, line=self.line(path), key=path or None)

    def expr_error(self, path: str, exc: ExpressionError, prefix: str = "") -> ExpressionError:
        """``exc`` (an unlocated expression error) located at ``path``, ``prefix`` before it."""
        return ExpressionError(
            prefix + exc.message, file=self.file, line=self.line(path), key=path or None
        )

    # -- structure ------------------------------------------------------------------------
    def mapping(
        self,
        value: Any,
        path: str,
        required: Sequence[str],
        optional: Sequence[str] = (),
        what: str = "",
    ) -> dict[str, Any]:
        """Check that ``value`` is a mapping with all ``required`` keys and no unknown key."""
        allowed = [*required, *optional]
        if not isinstance(value, dict):
            raise self.error(
                path,
                f"expected a mapping{what} with keys {', '.join(allowed)}, found "
                f"{describe(value)}",
            )
        for key in value:
            if key not in allowed:
                raise self.error(
                    child(path, key),
                    f"unknown key '{key}' ({did_you_mean(key, allowed)}allowed: "
                    f"{', '.join(allowed)})",
                )
        for key in required:
            if key not in value:
                where = f" in '{path}'" if path else " at the top level"
                raise self.error(
                    child(path, key),
                    f"missing key '{key}'{where} (required: {', '.join(required)})",
                )
        return value

    def list_(
        self,
        value: Any,
        path: str,
        *,
        what: str,
        length: int | None = None,
        min_length: int = 0,
        why: str = "",
    ) -> list[Any]:
        """Check that ``value`` is a list of ``length`` (or at least ``min_length``) entries."""
        if length is not None:
            want = f"a list of {length} {what}{why}"
        elif min_length > 0:
            want = f"a list of at least {min_length} {what}{why}"
        else:
            want = f"a list of {what}{why}"
        if not isinstance(value, list):
            raise self.error(path, f"expected {want}, found {describe(value)}")
        if (length is not None and len(value) != length) or len(value) < min_length:
            raise self.error(path, f"expected {want}, found {describe(value)}")
        return value

    # -- scalars --------------------------------------------------------------------------
    def number(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        gt: float | None = None,
        ge: float | None = None,
        lt: float | None = None,
        le: float | None = None,
    ) -> float:
        """Return the finite number (or constant expression) ``value``, checking its bounds."""
        cond = condition(name, gt, ge, lt, le)
        want = f"a number with {cond}" if cond else "a number"
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise self.error(path, f"expected {want}, found {describe(value)}")
        if isinstance(value, float) and not math.isfinite(value):
            finite = f"a finite number with {cond}" if cond else "a finite number"
            raise self.error(path, f"expected {finite}, found {fmt(value)}")
        try:
            x = constant_value(value)
        except ExpressionError as exc:
            raise self.expr_error(
                path, exc, f"expected {want} or a constant expression, found {describe(value)}: "
            ) from None
        shown = fmt(x) + (f" ('{value}')" if isinstance(value, str) else "")
        if abs(x) > MAX_ABS_NUMBER:
            digits = f" (an integer of {len(str(value))} digits)" if isinstance(value, int) else ""
            raise self.error(
                path,
                f"expected {want}, at most {MAX_ABS_NUMBER:g} in magnitude ({LIMITS_DOC}), "
                f"found {shown}{digits}",
            )
        if (
            (gt is not None and not x > gt)
            or (ge is not None and not x >= ge)
            or (lt is not None and not x < lt)
            or (le is not None and not x <= le)
        ):
            raise self.error(path, f"expected {want}, found {shown}")
        return x

    def integer(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        even: bool = False,
        ge: int | None = None,
        le: int | None = None,
        cap: int | None = None,
    ) -> int:
        """Return the integer ``value`` (integral floats accepted), checking parity and bounds;
        ``cap`` is an upper bound of :mod:`regfb_codegen.core.limits` (reported as such)."""
        if ge is not None and le is not None:
            cond = f"{ge} <= {name} <= {le}"
        elif ge is not None:
            cond = f"{name} >= {ge}"
        elif le is not None:
            cond = f"{name} <= {le}"
        else:
            cond = name
        want = ("an even integer " if even else "an integer ") + cond
        ok = isinstance(value, int) and not isinstance(value, bool)
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value, ok = int(value), True
        if not ok:
            found = fmt(value) if isinstance(value, float) else describe(value)
            raise self.error(path, f"expected {want}, found {found}")
        if (
            (even and value % 2)
            or (ge is not None and value < ge)
            or (le is not None and value > le)
        ):
            raise self.error(path, f"expected {want}, found {count(value)}")
        if cap is not None and value > cap:
            raise self.error(
                path, f"expected {want}, at most {cap} ({LIMITS_DOC}), found {count(value)}"
            )
        return int(value)

    def at_most(self, path: str, found: float, cap: float, what: str, detail: str = "") -> None:
        """Raise ``at most <cap> <what>, found <found> (<detail>; docs/spec.md, Limits)`` if
        ``found > cap`` (a cap of :mod:`regfb_codegen.core.limits`)."""
        if found > cap:
            raise self.error(path, f"at most {count(cap)} {what}, found {count(found)} ("
                             + (f"{detail}; " if detail else "") + f"{LIMITS_DOC})")

    def vector(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        length: int | None = None,
        min_length: int = 0,
        why: str = "",
        gt: float | None = None,
        ge: float | None = None,
    ) -> tuple[float, ...]:
        """Return a list of numbers as a tuple of floats, checking its length and bounds."""
        items = self.list_(
            value, path, what="numbers", length=length, min_length=min_length, why=why
        )
        return tuple(
            self.number(v, child(path, i), f"{name}[{i}]", gt=gt, ge=ge)
            for i, v in enumerate(items)
        )

    def choice(self, value: Any, path: str, options: Sequence[str]) -> str:
        """Return ``value`` if it is one of the strings ``options``."""
        listed = ", ".join(f"'{o}'" for o in options)
        if not isinstance(value, str) or value not in options:
            hint = did_you_mean(value, options) if isinstance(value, str) else ""
            raise self.error(
                path,
                f"expected one of {listed}, found {describe(value)}"
                + (f" ({hint.strip()})" if hint else ""),
            )
        return value

    def string(self, value: Any, path: str, what: str = "a string") -> str:
        """Return ``value`` if it is a string (``what`` names it in the message)."""
        if not isinstance(value, str):
            raise self.error(path, f"expected {what}, found {describe(value)}")
        return value

    def text(self, value: Any, path: str, *, lines: bool) -> str:
        """Free text: a string of printable characters (tabs, and line breaks if ``lines``).

        Free text is escaped wherever it reaches a generated file (:mod:`regfb_codegen.core.escape`);
        control, format (bidirectional overrides, zero-width), separator (U+2028, U+2029),
        surrogate, private-use and unassigned characters are rejected here.
        """
        text = self.string(value, path, "text (a string)")
        bad = unsafe_char(text, newlines=lines)
        if bad is not None:
            i, ch = bad
            allowed = "tabs and line breaks" if lines else "tabs (one line)"
            raise self.error(
                path,
                f"expected printable text (any printable character, {allowed}), found "
                f"{describe_char(ch)} at character {i + 1} of {describe(text)}",
            )
        return text

    def identifier_problem(self, path: str, what: str, value: str, problem: str | None,
                           hint: str = "") -> None:
        """Raise the located error for a name that :mod:`regfb_codegen.core.reserved` refuses."""
        if problem is not None:
            raise self.error(path, f"cannot use {what}'{value}': it {problem}{hint}")
