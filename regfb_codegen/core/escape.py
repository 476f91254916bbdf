"""Escaping of free text for the syntax of each generated file, and the rule for free text.

Spec strings reach generated files either as names (``name``, ``codegen.prefix``: checked by the
loader, see :mod:`regfb_codegen.core.reserved`) or as free text: the camera's ``units`` (in the C
comments and Python docstrings that document ``x_meas`` / ``r_meas``), the ``description`` of the
spec, and the ``descriptions`` a model may carry (:mod:`regfb_codegen.emit.codegen`). Free text is
never pasted into a file as it is: each target syntax has one function here, and
:data:`ESCAPERS` lists them by file kind (:func:`file_kind`).

=============== ===================================================================================
function        guarantees
=============== ===================================================================================
c_comment       one line that cannot end a ``/* */`` comment or start a nested one (``*/`` and
                ``/*`` are broken by a space), has no trigraph (``??`` is broken), no character
                that would split it (line breaks, U+2028, ...) and does not end in ``\\`` (a
                line splice); invisible and bidirectional-control characters are shown as
                ``<U+XXXX>`` (gcc's -Wbidi-chars, "Trojan Source")
c_string        a C99 string literal in plain ASCII: ``\\``, ``"``, ``?`` (trigraphs) escaped,
                everything else outside printable ASCII as octal escapes of its UTF-8 bytes
py_string       a Python string literal in plain ASCII (``\\xNN``, ``\\uXXXX``, ``\\UXXXXXXXX``)
py_docstring    the body of a ``\"\"\"`` docstring (not raw) whose value is exactly the text:
                backslashes doubled, a ``"`` escaped where it would start ``\"\"\"`` or touch the
                closing quotes, invisible characters as ``\\xNN`` / ``\\uXXXX`` escapes
hash_comment    one line for a ``#`` comment of Python, Make, CMake or ``.gitignore``: no line
                break, no trailing ``\\`` (GNU make continues a comment over it), no Python
                encoding declaration (``coding:``)
json_text       a JSON string: :func:`json.dumps` (ASCII)
mathtext_text   text for a matplotlib label: ``$`` escaped (mathtext is not parsed)
message_text    text for a one-line error message: whitespace runs as one space, invisible
                characters as ``\\x`` / ``\\u`` escapes
=============== ===================================================================================

The loader additionally rejects, in free text, every character :func:`unsafe_char` finds
(control characters other than tab and, where lines are allowed, newline; format characters such
as bidirectional overrides; U+2028/U+2029 line and paragraph separators; surrogates, private-use
and unassigned code points), so these escapes matter for text that comes from the Python API.
For printable text without ``*/``, ``/*``, ``??``, tabs, ``coding:`` and a trailing backslash,
:func:`c_comment` and :func:`hash_comment` return the text as it is, and :func:`py_docstring`
changes nothing but backslashes and quotes: the generated files of ordinary specs do not change.
"""

from __future__ import annotations

import json as _json
import re
import unicodedata
from collections.abc import Callable

__all__ = [
    "unsafe_char",
    "describe_char",
    "c_comment",
    "c_string",
    "py_string",
    "py_docstring",
    "hash_comment",
    "json_text",
    "mathtext_text",
    "message_text",
    "ESCAPERS",
    "file_kind",
]

#: Unicode categories never allowed in free text: control (other than tab/newline, see
#: :func:`unsafe_char`), format (bidi overrides, zero-width characters, BOM), surrogate, private
#: use, unassigned, line separator, paragraph separator.
_UNSAFE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


def _unsafe(ch: str) -> bool:
    return unicodedata.category(ch) in _UNSAFE_CATEGORIES


def unsafe_char(text: str, *, newlines: bool = False) -> tuple[int, str] | None:
    """The first character of ``text`` that free text must not contain.

    Parameters
    ----------
    text : str
        The free text.
    newlines : bool
        Whether ``"\\n"`` is allowed (multi-line text such as ``description``). Tab is always
        allowed.

    Returns
    -------
    tuple of (int, str) or None
        ``(index, character)`` of the first control, format, separator, surrogate, private-use
        or unassigned character, or ``None`` when there is none.
    """
    for i, ch in enumerate(text):
        if ch == "\t" or (newlines and ch == "\n"):
            continue
        if _unsafe(ch):
            return i, ch
    return None


def describe_char(ch: str) -> str:
    """A character for a message.

    Parameters
    ----------
    ch : str
        One character.

    Returns
    -------
    str
        ``U+2028 (LINE SEPARATOR)``: the code point and its Unicode name (the usual name of a
        control character, which has none in the Unicode database).
    """
    name = unicodedata.name(ch, "")
    if not name and unicodedata.category(ch) == "Cc":
        name = {"\0": "NULL", "\t": "CHARACTER TABULATION", "\n": "LINE FEED",
                "\x0b": "LINE TABULATION", "\x0c": "FORM FEED", "\r": "CARRIAGE RETURN",
                "\x1b": "ESCAPE", "\x7f": "DELETE", "\x85": "NEXT LINE"}.get(
                    ch, "control character")
    return f"U+{ord(ch):04X}" + (f" ({name})" if name else "")


def _visible(text: str, keep: str = "") -> str:
    """``text`` with every unsafe character except those in ``keep`` as ``<U+XXXX>``."""
    return "".join(f"<U+{ord(ch):04X}>" if _unsafe(ch) and ch not in keep else ch for ch in text)


def _one_line(text: str) -> str:
    """Line breaks (``\\r\\n``, ``\\n``, ``\\r``) and tabs as spaces; other unsafe characters
    (U+0085, U+2028, ...) stay for :func:`_visible`."""
    return re.sub(r"\r\n|[\r\n\t]", " ", text)


def _replace_until_stable(text: str, pairs: tuple[tuple[str, str], ...]) -> str:
    while True:
        new = text
        for old, rep in pairs:
            new = new.replace(old, rep)
        if new == text:
            return text
        text = new


def c_comment(text: str) -> str:
    """One line of a C ``/* */`` comment showing ``text``.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        A line without a line break that, inside ``/* ... */`` (after `` * `` or ``/* ``),
        cannot end the comment, open a nested one (gcc -Wcomment), form a trigraph (``-std=c99``
        translates ``??/`` to a backslash before comments are removed) or end in a backslash
        (a line splice). Line breaks and tabs become spaces, other invisible characters
        ``<U+XXXX>``.
    """
    line = _visible(_one_line(text))
    line = _replace_until_stable(line, (("*/", "* /"), ("/*", "/ *"), ("??", "? ?")))
    if line.endswith("\\"):
        line = line[:-1] + "<U+005C>"
    return line


def _quoted(text: str, extra: dict[str, str], other: Callable[[str], str]) -> str:
    """``text`` in double quotes: backslash, quote, newline and tab escaped as in C and Python,
    the characters of ``extra`` as given, printable ASCII kept, everything else by ``other``."""
    table = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", **extra}
    out = ['"']
    for ch in text:
        if ch in table:
            out.append(table[ch])
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.append(other(ch))
    out.append('"')
    return "".join(out)


def c_string(text: str) -> str:
    """A C99 string literal (with its quotes) whose value is the UTF-8 bytes of ``text``.

    Parameters
    ----------
    text : str
        Any text without surrogates.

    Returns
    -------
    str
        Printable ASCII only: ``\\\\``, ``\\"`` and ``\\?`` (no trigraph can form) escaped,
        newline and tab as ``\\n``, ``\\t``, every other byte as a three-digit octal escape.
    """
    return _quoted(text, {"?": "\\?"},
                   lambda ch: "".join(f"\\{b:03o}" for b in ch.encode("utf-8", "surrogatepass")))


def py_string(text: str) -> str:
    """A Python string literal (with its quotes) whose value is ``text``, in plain ASCII.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        Double-quoted; printable ASCII as it is (so a name gives what ``json.dumps`` gives),
        ``\\`` and ``\"`` escaped, everything else as ``\\n``, ``\\r``, ``\\t``, ``\\xNN``,
        ``\\uXXXX`` or ``\\UXXXXXXXX`` (not JSON's surrogate pairs, which Python reads as two
        code points).
    """
    return _quoted(text, {}, _py_escape_char)


def _py_escape_char(ch: str) -> str:
    code = ord(ch)
    if ch == "\r":
        return "\\r"
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def py_docstring(text: str) -> str:
    """The body of a triple-double-quoted (not raw) docstring whose value is exactly ``text``.

    Parameters
    ----------
    text : str
        Any text; line breaks are kept as line breaks (``\\r`` is escaped).

    Returns
    -------
    str
        Backslashes doubled, every ``"`` that is followed by two more or is the last character
        escaped (so ``\"\"\"`` cannot occur and the closing quotes cannot merge with the text),
        unsafe characters (NUL, ESC, U+2028, bidi controls, ...) as ``\\x``, ``\\u`` or ``\\U``
        escapes. Put it between ``\"\"\"`` and ``\"\"\"``; indentation the caller adds to
        continuation lines becomes part of the value, as in any docstring.
    """
    body = text.replace("\\", "\\\\")
    body = re.sub(r'"(?="")|"\Z', '\\\\"', body)
    return "".join(_py_escape_char(ch) if (_unsafe(ch) or ch == "\r") and ch not in "\n\t"
                   else ch for ch in body)


def hash_comment(text: str) -> str:
    """One line for a ``#`` comment (Python, Make, CMake, shell, ``.gitignore``).

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        Line breaks and tabs as spaces, other invisible characters ``<U+XXXX>``, a trailing
        backslash as ``<U+005C>`` (GNU make continues a comment line that ends in one) and
        ``coding:`` / ``coding=`` broken by a space (a Python encoding declaration on the first
        two lines of a file).
    """
    line = _visible(_one_line(text))
    line = re.sub(r"(coding)([:=])", r"\1 \2", line)
    if line.endswith("\\"):
        line = line[:-1] + "<U+005C>"
    return line


def json_text(text: str) -> str:
    """A JSON string literal.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        :func:`json.dumps` of ``text`` (with its quotes), ASCII only.
    """
    return _json.dumps(text, ensure_ascii=True)


def mathtext_text(text: str) -> str:
    """Text for a matplotlib label that shows exactly ``text``.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        ``text`` with every ``$`` escaped, so that matplotlib does not parse it as mathtext
        (an unbalanced ``$\\frac`` would make saving the figure fail).
    """
    return text.replace("$", r"\$")


def message_text(text: str) -> str:
    """Text for a one-line message on a terminal.

    Parameters
    ----------
    text : str
        Any text (a hostile spec string shown in an error).

    Returns
    -------
    str
        Runs of whitespace (line breaks, U+2028, ...) as one space, other unsafe characters
        (NUL, ESC, bidi controls, ...) as ``\\x`` / ``\\u`` escapes: the string cannot split
        the line or drive the terminal.
    """
    return "".join(_py_escape_char(ch) if _unsafe(ch) else ch for ch in " ".join(text.split()))


#: The escaping function of free text, by file kind and context.
ESCAPERS: dict[str, dict[str, Callable[[str], str]]] = {
    "c": {"comment": c_comment, "string": c_string},
    "python": {"comment": hash_comment, "string": py_string, "docstring": py_docstring},
    "make": {"comment": hash_comment},
    "cmake": {"comment": hash_comment},
    "gitignore": {"comment": hash_comment},
    "json": {"string": json_text},
}


def file_kind(path: str) -> str:
    """The kind of a generated file (a key of :data:`ESCAPERS`) from its path.

    Parameters
    ----------
    path : str
        Relative POSIX path of the file in the generated folder.

    Returns
    -------
    str
        ``"c"`` (``.c``, ``.h`` and the ``.ld`` linker script, whose comments are C comments),
        ``"python"``, ``"make"`` (``Makefile``, ``*.cm4``), ``"cmake"``, ``"gitignore"`` or
        ``"json"``.

    Raises
    ------
    ValueError
        For a file of no known kind.
    """
    base = path.rsplit("/", 1)[-1]
    if base.endswith((".c", ".h", ".ld")):
        return "c"
    if base.endswith(".py"):
        return "python"
    if base == "Makefile" or base.endswith(".cm4"):
        return "make"
    if base == "CMakeLists.txt" or base.endswith(".cmake"):
        return "cmake"
    if base == ".gitignore":
        return "gitignore"
    if base.endswith(".json"):
        return "json"
    raise ValueError(f"no escaping rules for the file {path!r}")
