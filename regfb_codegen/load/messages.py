"""How a spec's values are shown in the loader's error messages.

One wording for every section: a number with at most 12 significant digits, what was found
("a boolean (true)", "the string 'abc'", "a list of 3 entries"), a count or size, a
"did you mean" hint, and the key path of a child (``robot.links[1].mass``). Free text is shown
through :func:`regfb_codegen.core.escape.message_text` (docs/spec.md, Names and free text).
"""

from __future__ import annotations

import datetime as _dt
import difflib
import math
from collections.abc import Sequence
from typing import Any

from regfb_codegen.core.escape import message_text

__all__ = ["fmt", "describe", "count", "did_you_mean", "child", "condition"]


def fmt(value: float) -> str:
    """Format a number for a message.

    Parameters
    ----------
    value : float
        The number.

    Returns
    -------
    str
        At most 12 significant digits (``%.12g``).
    """
    return f"{value:.12g}"


def describe(value: Any) -> str:
    """Describe what was found, for messages.

    Parameters
    ----------
    value : Any
        A value of the plain YAML data.

    Returns
    -------
    str
        ``"nothing (null)"``, ``"a boolean (true)"``, ``"the number 3"``, ``"the string 'abc'"``
        (shortened past 60 characters), ``"a list of 2 entries"``, ``"a mapping"``, ...
    """
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({'true' if value else 'false'})"
    if isinstance(value, (int, float)):
        text = fmt(value) if isinstance(value, float) else str(value)
        return "the number " + (text if len(text) <= 20 else text[:17] + "...")
    if isinstance(value, str):
        text = message_text(value)
        text = text if len(text) <= 60 else text[:57] + "..."
        return f"the string '{text}'"
    if isinstance(value, list):
        n = len(value)
        return "an empty list" if n == 0 else f"a list of {n} entr{'y' if n == 1 else 'ies'}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (_dt.date, _dt.datetime)):
        return f"a date ({value})"
    if isinstance(value, bytes):
        return "binary data"
    return f"a value of type {type(value).__name__}"


def count(value: float) -> str:
    """A count or size for a message.

    Parameters
    ----------
    value : float
        An integer or a float.

    Returns
    -------
    str
        ``12,345``, ``1e+12`` or ``an integer of 300 digits``.
    """
    if isinstance(value, int):
        text = str(value)
        return f"{value:,}" if len(text) <= 16 else f"an integer of {len(text)} digits"
    if math.isfinite(value) and value.is_integer() and abs(value) < 1e16:
        return f"{int(value):,}"
    return fmt(value)


def did_you_mean(word: str, options: Sequence[str]) -> str:
    """A hint naming the closest of ``options``.

    Parameters
    ----------
    word : str
        What was given.
    options : Sequence of str
        What is allowed.

    Returns
    -------
    str
        ``"did you mean 'x'? "`` (with its trailing space), or ``""`` if nothing is close.
    """
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


def child(path: str, key: str | int) -> str:
    """The key path of an entry of ``path``.

    Parameters
    ----------
    path : str
        The parent's key path (``""`` for the top level).
    key : str or int
        A mapping key or a list index.

    Returns
    -------
    str
        ``path.key``, ``path[i]`` or ``key`` at the top level.
    """
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def condition(
    name: str, gt: float | None, ge: float | None, lt: float | None, le: float | None
) -> str:
    """The bounds of a number as a condition.

    Parameters
    ----------
    name : str
        The number's name in the message.
    gt, ge, lt, le : float or None
        Strict and non-strict lower and upper bounds (``None``: no bound).

    Returns
    -------
    str
        ``"k_r > 0"``, ``"0 < kappa < 1"``, ``"x <= 2"``, or ``""`` without bounds.
    """
    lower = f"{fmt(gt)} < " if gt is not None else (f"{fmt(ge)} <= " if ge is not None else "")
    upper = f" < {fmt(lt)}" if lt is not None else (f" <= {fmt(le)}" if le is not None else "")
    if lower and upper:
        return f"{lower}{name}{upper}"
    if lower:  # write "k_r > 0" rather than "0 < k_r"
        bound = gt if gt is not None else ge
        op = ">" if gt is not None else ">="
        return f"{name} {op} {fmt(bound)}"  # type: ignore[arg-type]
    if upper:
        return f"{name}{upper}"
    return ""
