"""Spec text never becomes code: hostile strings in every free-text field and every name.

:data:`CORPUS` holds hostile strings (comment terminators, quotes, backslashes, control and
invisible characters, a newline before a preprocessor line, jinja, Make and CMake syntax, shell
substitutions, Unicode separators, ...). Each goes

- into every string field of a spec (free text: ``description``, ``task.r.camera.units``; names:
  ``name``, ``codegen.prefix``; an expression; a mapping key), where the loader either rejects it
  with a located one-line ``SpecError`` or keeps it exactly (the outcome per field is written here
  from the rules of docs/spec.md, "Names and free text", not asked from the code), and
- through every escaping function of :mod:`regfb_codegen.core.escape`, judged by the tool that reads
  the target syntax: gcc and clang (strict flags, and the preprocessor's output, which has no
  comments), the Python tokenizer, GNU make, ``cmake -P``, ``git check-ignore``, matplotlib.

A representative payload spec (:data:`PAYLOAD_UNITS`) is generated, compiled (``make
test-strict``, the library), imported (both Python modules) and run through ``regfb simulate``
and ``regfb verify``; payloads try to create marker files (``/tmp/regfb_pwned_escape_*``), which
must never exist. Reserved prefixes and names are checked against independent sources (the
running interpreter's ``sys.stdlib_module_names`` and ``keyword.kwlist``, the headers gcc really
includes, the files of a committed generated folder).
"""

from __future__ import annotations

import ast
import io
import keyword
import re
import shutil
import subprocess
import sys
import types
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from regfb_codegen import cli, load_spec
from regfb_codegen.core.escape import (
    ESCAPERS,
    c_comment,
    c_string,
    file_kind,
    hash_comment,
    mathtext_text,
    message_text,
    py_docstring,
    py_string,
)
from regfb_codegen.core.reserved import (
    C_HEADERS,
    FOLDER_FILES,
    PREFIX_FILES,
    PYTHON_KEYWORDS,
    PYTHON_MODULES,
    name_problem,
    prefix_problem,
)
from regfb_codegen.emit import codegen
from regfb_codegen.emit.pyemit import format_docstring
from regfb_codegen.errors import ExpressionError, GenerationError, SpecError
from regfb_codegen.load.sections import trajectory as _trajectory_section

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BASE_SPEC = HERE / "fw_specs" / "planar4_two_points.yaml"
P52 = ROOT / "specs" / "paper_5_2_field_of_view.yaml"
P51_GENERATED = ROOT / "generated" / "paper_5_1_singularity"

MARKERS = tuple(
    Path(f"/tmp/regfb_pwned_escape_{k}") for k in ("c", "py", "make", "cmake", "sh", "jinja")
)
HAS_CLANG = shutil.which("clang") is not None
HAS_CMAKE = shutil.which("cmake") is not None
HAS_GIT = shutil.which("git") is not None
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wcomment", "-Wtrigraphs"]

# ----------------------------------------------------------------------------- the corpus
# (id, text, kinds): "nl" = contains a line feed, "ctl" = contains a character the free-text
# rule excludes (control other than tab / line feed, format, separator U+2028/U+2029, surrogate,
# private use, unassigned), judged by hand from the Unicode tables.
_C_PWN = ('*/ __attribute__((constructor)) static void regfb_pwn(void) { extern int '
          'system(const char *); system("touch /tmp/regfb_pwned_escape_c"); } /*')
_PY_PWN_DQ = '""" ; open("/tmp/regfb_pwned_escape_py", "w") ; """'
_PY_PWN_SQ = "''' ; __import__('os').system('touch /tmp/regfb_pwned_escape_py') ; '''"
CORPUS: list[tuple[str, str, frozenset[str]]] = [
    (i, t, frozenset(k.split()))
    for i, t, k in [
        ("c_close", "*/", ""),
        ("c_open", "/*", ""),
        ("c_close_open", "*/*", ""),
        ("c_constructor", _C_PWN, ""),
        ("c_line_comment", "// note */ int regfb_pwn_line;", ""),
        ("trailing_backslash", "volts \\", ""),
        ("backslash_run", "\\\\\\", ""),
        ("backslash_newline_define", "x\\\n#define regfb_pwn 1", "nl"),
        ("newline_include", '\n#include "/etc/passwd"', "nl"),
        ("newline_define", "\n#define controller regfb_pwn", "nl"),
        ("crlf_pragma", "\r\n#pragma GCC poison int", "nl ctl"),
        ("trigraph_backslash", "??/", ""),
        ("trigraph_hash", "??=define regfb_pwn", ""),
        ("trigraph_run", "???/", ""),
        ("dq_triple", '"""', ""),
        ("sq_triple", "'''", ""),
        ("dq_run", '""""""""', ""),
        ("dq_end", 'ends with a quote"', ""),
        ("py_break_dq", _PY_PWN_DQ, ""),
        ("py_break_sq", _PY_PWN_SQ, ""),
        ("py_backslash_quotes", '\\"""', ""),
        ("py_newline_code", '\nimport os; os.system("touch /tmp/regfb_pwned_escape_py")\n', "nl"),
        ("py_coding", "# -*- coding: latin-1 -*-", ""),
        ("nul", "a\x00b", "ctl"),
        ("escape_sequence", "\x1b[31mred\x1b[0m", "ctl"),
        ("bell", "\x07", "ctl"),
        ("delete", "\x7f", "ctl"),
        ("backspaces", "abc\x08\x08\x08xyz", "ctl"),
        ("next_line", "a\x85#define regfb_pwn", "ctl"),
        ("line_separator", "a\u2028#define regfb_pwn", "ctl"),
        ("paragraph_separator", "a\u2029b", "ctl"),
        ("bidi_override", "\u202e*/ int regfb_pwn; /*", "ctl"),
        ("bidi_isolate", "\u2066x\u2069", "ctl"),
        ("zero_width_space", "a\u200bb", "ctl"),
        ("byte_order_mark", "\ufeffV", "ctl"),
        ("vt_ff", "a\x0b\x0cb", "ctl"),
        ("surrogate", "\ud800", "ctl"),
        ("private_use", "\ue000", "ctl"),
        ("unassigned", "\u0378", "ctl"),
        ("jinja_expression", "{{ 7*7 }}", ""),
        ("jinja_statement", "{% for x in range(3) %}x{% endfor %}", ""),
        ("jinja_comment", "{# hidden #}", ""),
        ("jinja_escape", "{% endraw %}{{ lipsum.__globals__.os.popen('touch "
                         "/tmp/regfb_pwned_escape_jinja').read() }}", ""),
        ("make_shell", "$(shell touch /tmp/regfb_pwned_escape_make)", ""),
        ("make_eval", "$(eval all: ; touch /tmp/regfb_pwned_escape_make)", ""),
        ("make_variables", "$$HOME $(MAKE) ${CC} $@", ""),
        ("cmake_variables", "${CMAKE_COMMAND} $ENV{HOME}", ""),
        ("cmake_bracket", "#[[ ]] ]=]", ""),
        ("cmake_command", '") execute_process(COMMAND touch /tmp/regfb_pwned_escape_cmake) #',
         ""),
        ("shell_substitution", "`touch /tmp/regfb_pwned_escape_sh` $(touch "
                               "/tmp/regfb_pwned_escape_sh)", ""),
        ("printf_format", "%s%n%x%%", ""),
        ("json_break", '"}, "regfb_pwn": {"', ""),
        ("mathtext", "$\\frac{1}{0}$ $", ""),
        ("units_unicode", "µm·s⁻¹ °C Ω", ""),
        ("emoji", "🤖 px", ""),
        ("cjk", "ピクセル", ""),
        ("nbsp", "a\u00a0b", ""),
        ("combining", "e\u0301", ""),
        ("tab", "a\tb", ""),
        ("long", "x" * 300, ""),
        ("html", "<script>alert(1)</script>", ""),
        ("sql", "' OR 1=1 --", ""),
        ("spaces", "   ", ""),
        ("empty", "", ""),
    ]
]
CORPUS_IDS = [c[0] for c in CORPUS]


@pytest.fixture(autouse=True)
def _no_marker():
    """Every test starts without marker files and must not leave one."""
    for m in MARKERS:
        if m.exists():
            m.unlink()
    yield
    made = [str(m) for m in MARKERS if m.exists()]
    assert not made, f"a payload ran: {made}"


def _yq(text: str) -> str:
    """``text`` as a YAML double-quoted scalar in plain ASCII (escapes for everything else)."""
    out = ['"']
    for ch in text:
        o = ord(ch)
        if ch == "\\":
            out.append("\\\\")
        elif ch == '"':
            out.append('\\"')
        elif 0x20 <= o < 0x7F:
            out.append(ch)
        elif o < 0x100:
            out.append(f"\\x{o:02x}")
        elif o < 0x10000:
            out.append(f"\\u{o:04x}")
        else:
            out.append(f"\\U{o:08x}")
    out.append('"')
    return "".join(out)


def _one_line_printable(message: str) -> bool:
    return all(ch.isprintable() for ch in message)


# ----------------------------------------------------------------------------- A: the loader
#: The base spec without its comment lines (hundreds of loads: YAML scanning is most of a load).
_BASE = "".join(line for line in BASE_SPEC.read_text(encoding="utf-8").splitlines(True)
                if not line.lstrip().startswith("#"))


@pytest.fixture(autouse=True)
def _few_trajectory_samples(monkeypatch):
    """The loader samples x_d(t) 2000 times per coordinate to check it stays in the task region;
    the base trajectory is the same in every case here, so 50 samples decide the same (and keep
    hundreds of loads fast)."""
    monkeypatch.setattr(_trajectory_section, "TRAJECTORY_SAMPLES", 50)

#: field -> (key path, substitution into the base spec)
FIELDS: dict[str, tuple[str, tuple[str, str]]] = {
    "units": ("task.r.camera.units", ("units: m}}", "units: {q}}}")),
    "description": ("description", ("name: planar4_two_points\n",
                                    "name: planar4_two_points\ndescription: {q}\n")),
    "prefix": ("codegen.prefix", ("prefix: regfb_p4m", "prefix: {q}")),
    "name": ("name", ("name: planar4_two_points", "name: {q}")),
    "expression": ("trajectory[0].varying[0]", ('varying: ["0.02*cos(t)"', "varying: [{q}")),
    "key": ("controller", ("  k_p: 1\n", "  k_p: 1\n  {q}: 1\n")),
}


def _hostile_spec(tmp_path: Path, field: str, text: str) -> tuple[Path, str, int]:
    key, (old, new) = FIELDS[field]
    q = _yq(text)
    assert yaml.safe_load(f"v: {q}")["v"] == text  # the test's own YAML writer is exact
    assert _BASE.count(old) == 1
    spec_text = _BASE.replace(old, new.replace("{q}", q))
    marker = new.replace("{q}", q).splitlines()[-1]
    line = next(i for i, text_line in enumerate(spec_text.splitlines(), 1)
                if marker in text_line)
    path = tmp_path / "hostile.yaml"
    path.write_text(spec_text, encoding="utf-8")
    return path, key, line


def _expected_accept(field: str, kinds: frozenset[str]) -> bool:
    """docs/spec.md, "Names and free text": units is one line of printable text, description
    printable text with line breaks; names, expressions and keys of the corpus are refused."""
    if field == "units":
        return not kinds & {"nl", "ctl"}
    if field == "description":
        return "ctl" not in kinds
    return False


#: Names refuse every corpus string by their pattern already (no need to run all of them):
#: the strings most likely to slip through a pattern (quotes, line breaks, NUL, separators).
NAME_SUBSET = ("c_constructor", "trailing_backslash", "newline_define", "crlf_pragma",
               "trigraph_hash", "py_break_dq", "nul", "escape_sequence", "next_line",
               "line_separator", "bidi_override", "byte_order_mark", "jinja_expression",
               "make_shell", "cmake_variables", "units_unicode", "nbsp", "combining", "long",
               "spaces", "empty")
LOADER_CASES = [
    pytest.param(field, case, text, kinds, id=f"{case}-{field}")
    for case, text, kinds in CORPUS
    for field in FIELDS
    if field not in ("prefix", "name") or case in NAME_SUBSET
]


@pytest.mark.parametrize(("field", "case", "text", "kinds"), LOADER_CASES)
def test_loader_rejects_or_keeps_exactly(tmp_path, field, case, text, kinds):
    path, key, line = _hostile_spec(tmp_path, field, text)
    if _expected_accept(field, kinds):
        spec = load_spec(path)
        if field == "units":
            assert spec.r.camera.units == text
        else:
            assert spec.description == text.strip()
        return
    with pytest.raises(SpecError) as info:
        load_spec(path)
    err = info.value
    assert err.__cause__ is None
    assert err.file == str(path) and err.line == line, err.one_line()
    if field == "key":  # a key may hold printable characters and spaces (no tab, NBSP, ...)
        printable = all(ch.isprintable() or ch == " " for ch in text)
        assert err.key == (f"controller.{text}" if printable else "controller"), err.one_line()
        assert ("unknown key" if printable else "expected a key of printable characters") in (
            err.message)
    else:
        assert err.key == key, err.one_line()
    if field == "expression":
        assert isinstance(err, ExpressionError)
    if field == "prefix":
        assert "C identifier" in err.message
    if field == "name":
        assert "expected a name of letters" in err.message
    if field in ("units", "description"):
        assert "expected printable text" in err.message
    one = err.one_line()
    assert one.startswith(f"{path}:{line}: ")
    assert _one_line_printable(one), repr(one)


#: A hostile string in a raw YAML file (not an escape of a quoted scalar): the YAML reader either
#: refuses it (with a line) or reads a value the loader then judges.
RAW_FILE_CASES = [
    ("nul", "a\x00b"),
    ("escape", "a\x1bb"),
    ("line_separator", "a\u2028b"),
    ("next_line", "a\x85b"),
    ("bidi_override", "a\u202eb"),
    ("del", "a\x7fb"),
]


@pytest.mark.parametrize("where", ["comment", "quoted", "plain"])
@pytest.mark.parametrize(("case", "raw"), RAW_FILE_CASES, ids=[c for c, _ in RAW_FILE_CASES])
def test_raw_characters_in_the_file(tmp_path, case, raw, where):
    """Written into the file as they are: refused with a line, or (in a YAML comment, or where
    YAML reads the character as a line break) never part of an accepted value."""
    path = tmp_path / "raw.yaml"
    value = {"comment": "ok  # a" + raw + "b", "quoted": f'"a{raw}b"', "plain": f"a{raw}b"}[where]
    text = _BASE.replace("name: planar4_two_points\n",
                         f"name: planar4_two_points\ndescription: {value}\n")
    path.write_bytes(text.encode("utf-8"))
    try:
        spec = load_spec(path)
    except SpecError as err:
        assert err.line is not None and err.file == str(path)
        assert _one_line_printable(err.one_line()), repr(err.one_line())
        return
    assert raw not in spec.description


CLI_CASES = [
    ("prefix", "math", "shadows the header <math.h>"),
    ("prefix", "int", "is a C keyword"),
    ("prefix", "import", "is a Python keyword"),
    ("prefix", "numpy", "shadows the Python module 'numpy'"),
    ("prefix", _C_PWN, "expected a C identifier"),
    ("name", "codegen", "the default prefix (regfb_ + name) 'regfb_codegen'"),
    ("name", "con", "Windows device name"),
    ("units", "V\u2028#define regfb_pwn", "U+2028 (LINE SEPARATOR)"),
    ("description", "\x1b]0;pwned\x07", "U+001B (ESCAPE)"),
    ("expression", "0.02*cos(t) # */ int regfb_pwn; /*", "character '#'"),
    ("key", "k\x1b[2J", "expected a key of printable characters"),
]


@pytest.mark.parametrize(("field", "text", "fragment"), CLI_CASES,
                         ids=[f"{f}-{i}" for i, (f, _, _) in enumerate(CLI_CASES)])
def test_cli_exit_2_one_located_line_no_output(tmp_path, capsys, field, text, fragment):
    path, key, line = _hostile_spec(tmp_path, field, text)
    if field == "name":  # the default prefix is derived from the name
        path.write_text(path.read_text().replace("  prefix: regfb_p4m\n", ""))
    out = tmp_path / "out"
    assert cli.main(["generate", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"regfb: error: {path}:{line}: {key}")
    assert fragment in err and _one_line_printable(err.rstrip("\n"))
    assert not out.exists()


# ----------------------------------------------------------------------------- B: names
#: (prefix, the rule that refuses it): each from a clause of a standard or a tool's documentation
REJECTED_PREFIXES = [
    ("_regfb", "begins with '_'"),            # C99 7.1.3
    ("_Regfb", "begins with '_'"),
    ("regfb__p51", "'__'"),                   # C++ [lex.name]
    ("regfb_", "ends with '_'"),
    ("auto", "C keyword"), ("int", "C keyword"), ("Bool", None), ("_Bool", "begins with '_'"),
    ("alignas", "C keyword"), ("typeof", "C keyword"), ("restrict", "C keyword"),
    ("import", "Python keyword"), ("lambda", "Python keyword"), ("None", "Python keyword"),
    ("tower", "<ctype.h>"), ("isolated", "<ctype.h>"),       # C99 7.26.2 is/to + lowercase
    ("strider", "<string.h>"), ("memo", "<string.h>"),        # 7.26.11 str/mem
    ("wcsx", "<wchar.h>"),                                     # 7.26.12
    ("elbow", "<errno.h>"), ("E2", "<errno.h>"),               # 7.26.3 E + digit/uppercase
    ("fe", "<fenv.h>"), ("lc", "<locale.h>"),                  # 7.26.6 FE_, LC_
    ("sigma", "<signal.h>"), ("sig", "<signal.h>"),            # 7.26.9 SIG, SIG_
    ("PRIx", "<inttypes.h>"), ("scnx", "<inttypes.h>"),        # 7.26.4
    ("interp", "<stdint.h>"), ("uint8", "<stdint.h>"),         # 7.26.8 (P_REAL_C ends in _C)
    ("time", "<time.h>"), ("atomic", "<stdatomic.h>"),
    ("math", "<math.h>"), ("stdio", "<stdio.h>"), ("stdint", "<stdint.h>"),
    ("Math", "<math.h>"), ("features", "<features.h>"), ("unistd", "<unistd.h>"),
    ("os", "Python module 'os'"), ("ctypes", "Python module 'ctypes'"),
    ("json", "Python module 'json'"), ("numpy", "Python module 'numpy'"),
    ("casadi", "Python module 'casadi'"), ("control", "Python module 'control'"),
    ("regfb_codegen", "Python module 'regfb_codegen'"), ("yaml", "Python module 'yaml'"),
    ("jinja2", "Python module 'jinja2'"), ("Numpy", "compared without case"),
    ("sitecustomize", "Python module 'sitecustomize'"), ("conftest", "Python module"),
    ("setup", "Python module 'setup'"),
    ("example_main", None), ("cm4_support", "<cm4_support.h>"), ("test_runner", None),
    ("test_fenv", None), ("bench_harness", "another file regfb writes"),
    ("all", "CMake reserves"), ("test", "CMake reserves"), ("install", "CMake reserves"),
    ("help", "CMake reserves"), ("nightly", "CMake reserves"),
    ("cmake", "CMake"), ("cmake_arm", "CMake"), ("ctest", "CMake"), ("cpack_x", "CMake"),
    ("con", "Windows device"), ("NUL", "Windows device"), ("com1", "Windows device"),
    ("lpt9", "Windows device"), ("aux", "Windows device"),
]
ACCEPTED_PREFIXES = ["regfb_p51", "regfb_p4m", "regfb_elbow3", "p", "q", "arm", "scara",
                     "my_robot_v2", "Robot1", "e_arm", "imu", "xyz", "fakefb", "standin", "demo",
                     "p51_img", "regfb_math", "mathx", "osx", "x_ctypes"]


@pytest.mark.parametrize(("prefix", "fragment"), REJECTED_PREFIXES,
                         ids=[p for p, _ in REJECTED_PREFIXES])
def test_reserved_prefix_is_a_located_error(tmp_path, prefix, fragment):
    path, key, line = _hostile_spec(tmp_path, "prefix", prefix)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    err = info.value
    assert (err.key, err.line) == ("codegen.prefix", line), err.one_line()
    assert f"cannot use '{prefix}': it " in err.message, err.one_line()
    if fragment is not None:
        assert fragment in err.message, err.one_line()
    # the renderer refuses the same prefixes (a model built from the Python API)
    assert prefix_problem(prefix) is not None


@pytest.mark.parametrize("prefix", ACCEPTED_PREFIXES)
def test_ordinary_prefix_is_accepted(tmp_path, prefix):
    path, _, _ = _hostile_spec(tmp_path, "prefix", prefix)
    assert load_spec(path).codegen.prefix == prefix


@pytest.mark.parametrize(("name", "bad"), [
    ("planar4", False), ("my.robot-1", False), ("x.", True), ("a.b.", True), ("con", True),
    ("CON", True), ("con.spec", True), ("aux", True), ("com7", True), ("lpt1.x", True),
    ("console", False), ("nul_robot", False),
])
def test_name_rules(tmp_path, name, bad):
    path, _, line = _hostile_spec(tmp_path, "name", name)
    if not bad:
        assert load_spec(path).name == name
        return
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert (info.value.key, info.value.line) == ("name", line)
    assert name_problem(name) is not None


def test_default_prefix_from_name_is_checked_at_name(tmp_path):
    path, _, line = _hostile_spec(tmp_path, "name", "a__b")
    path.write_text(path.read_text().replace("  prefix: regfb_p4m\n", ""))
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert (info.value.key, info.value.line) == ("name", line)
    assert "'regfb_a__b'" in info.value.message and "set codegen.prefix" in info.value.message


def test_python_lists_cover_the_running_interpreter():
    """Independent source: the interpreter running the tests (any of 3.10 to 3.13)."""
    public = {m for m in sys.stdlib_module_names if not m.startswith("_")}
    assert public <= PYTHON_MODULES, sorted(public - PYTHON_MODULES)
    assert set(keyword.kwlist) == PYTHON_KEYWORDS


def test_generated_python_imports_only_listed_modules():
    """Every module a generated Python file imports is one no prefix may shadow."""
    for path in P51_GENERATED.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            for n in names:
                top = n.split(".")[0]
                assert top.startswith("_") or top in PYTHON_MODULES, (path.name, n)


def _include_roots(cc: list[str]) -> list[Path]:
    p = subprocess.run([*cc, "-xc", "-E", "-v", "-"], input="", capture_output=True, text=True)
    block = p.stderr.split("#include <...> search starts here:")[1].split("End of search")[0]
    return [Path(line.strip()).resolve() for line in block.splitlines() if line.strip()]


@pytest.mark.parametrize("cc", [
    ["gcc"], ["clang"],
    ["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
], ids=["gcc", "clang", "arm-none-eabi-gcc"])
def test_c_headers_cover_what_the_generated_code_includes(tmp_path, cc):
    """Independent source: ``cc -H`` on the committed generated C lists every header it opens;
    each one found at the top of a system include folder (``<name.h>``, which ``-I.`` would let
    a generated ``name.h`` shadow) must be in C_HEADERS."""
    if shutil.which(cc[0]) is None:
        pytest.skip(f"{cc[0]} not installed")
    roots = _include_roots(cc)
    sources = [P51_GENERATED / "test" / "test_runner.c", P51_GENERATED / "test" / "test_fenv.c",
               P51_GENERATED / "example" / "loop.c", P51_GENERATED / "example_main.c"]
    top: set[str] = set()
    for src in sources:
        if cc[0].startswith("arm") and src.name in ("test_fenv.c", "loop.c"):
            continue  # host-only programs
        p = subprocess.run([*cc, "-std=c99", "-H", "-fsyntax-only", f"-I{P51_GENERATED}",
                            f"-I{P51_GENERATED / 'test'}", f"-I{P51_GENERATED / 'cortex_m4'}",
                            str(src)], capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        for line in p.stderr.splitlines():
            m = re.match(r"^\.+ (.+\.h)$", line)
            if not m:
                continue
            path = Path(m.group(1)).resolve()
            if path.parent in roots:
                top.add(path.stem)
    assert {"math", "stdint", "stdio"} <= top  # the search found the headers at all
    # only a header whose name a prefix can spell (an identifier) can be shadowed
    top = {h for h in top if re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", h)}
    missing = {h for h in top if h.lower() not in {c.lower() for c in C_HEADERS}}
    assert not missing, sorted(missing)


def test_a_header_in_the_folder_shadows_the_system_one(tmp_path):
    """The premise of the C_HEADERS rule: with -I. a generated math.h replaces <math.h>."""
    (tmp_path / "math.h").write_text("#error shadowed\n")
    (tmp_path / "a.c").write_text("#include <math.h>\nint a;\n")
    p = subprocess.run(["gcc", "-std=c99", "-I.", "-fsyntax-only", "a.c"], cwd=tmp_path,
                       capture_output=True, text=True)
    assert p.returncode != 0 and "shadowed" in p.stderr


def test_folder_files_are_those_of_a_generated_folder():
    """FOLDER_FILES lists exactly the files of a committed folder not named after the prefix;
    the prefix files are PREFIX_FILES; every quoted #include names one of them."""
    prefix = "regfb_p51"
    names = {p.name for p in P51_GENERATED.rglob("*")
             if p.is_file() and not {"build", "__pycache__"} & set(p.parts)}
    mine = {prefix + s for s in PREFIX_FILES} - {prefix + "_sim.c"}  # _sim.c: the cache build
    assert mine <= names and names - mine == set(FOLDER_FILES)
    quoted = set()
    for path in P51_GENERATED.rglob("*"):
        if path.suffix in (".c", ".h"):
            quoted |= set(re.findall(r'#include "([^"]+)"', path.read_text(encoding="utf-8")))
    assert quoted <= names


def test_every_generated_file_has_a_kind():
    for path in P51_GENERATED.rglob("*"):
        if path.is_file() and not {"build", "__pycache__"} & set(path.parts):
            assert file_kind(path.relative_to(P51_GENERATED).as_posix()) in ESCAPERS


# ----------------------------------------------------------------------------- C: escapers
def _run(cmd: list[str], cwd: Path, **kw: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120, **kw)


def _c_comment_source(items: list[tuple[int, str]]) -> str:
    """Each text in a one-line and in a block comment, then a declaration that must survive."""
    out = []
    for i, text in items:
        line = c_comment(text)
        out.append(f"/* {line} */\n/*\n * {line}\n * {line}\n */\nint regfb_ok_{i};\n")
    return "".join(out)


@pytest.fixture(scope="module")
def c_comment_batch(tmp_path_factory):
    """All corpus strings in one file: (compiled by gcc and clang, preprocessed text)."""
    d = tmp_path_factory.mktemp("c_comment")
    (d / "all.c").write_text(_c_comment_source(list(enumerate(t for _, t, _ in CORPUS))),
                             encoding="utf-8")
    ok = all(_run([cc, *STRICT, "-fsyntax-only", "all.c"], d).returncode == 0
             for cc in ("gcc", "clang") if shutil.which(cc))
    pre = _run(["gcc", "-std=c99", "-E", "-P", "all.c"], d).stdout
    return d, ok, pre


@pytest.fixture(scope="module")
def c_string_batch(tmp_path_factory):
    """All corpus strings as C literals, compared byte for byte with Python's UTF-8 encoding;
    returns the indices the C program reports wrong (None if it did not build)."""
    d = tmp_path_factory.mktemp("c_string")
    src = ["#include <stdio.h>", "#include <string.h>", "int main(void) {", "  int bad = 0;"]
    for i, (_, text, _) in enumerate(CORPUS):
        data = text.encode("utf-8", "surrogatepass")
        init = ", ".join(str(b) for b in data) or "0"
        src.append(f"  {{ static const char s[] = {c_string(text)};")
        src.append(f"    static const unsigned char e[] = {{{init}}};")
        src.append(f"    if (sizeof s - 1 != {len(data)} || memcmp(s, e, {len(data)}) != 0) "
                   f"{{ printf(\"bad {i}\\n\"); bad = 1; }} }}")
    src += ["  return bad;", "}"]
    (d / "s.c").write_text("\n".join(src) + "\n", encoding="ascii")
    results = {}
    for cc in ("gcc", "clang"):
        if not shutil.which(cc):
            continue
        p = _run([cc, *STRICT, "-o", f"s_{cc}", "s.c"], d)
        if p.returncode != 0:
            results[cc] = None
            continue
        r = _run([f"./s_{cc}"], d)
        results[cc] = {int(m) for m in re.findall(r"bad (\d+)", r.stdout)}
    return results


def _interleaved(texts: list[str], comment: str, statement: str) -> str:
    return "".join(f"{comment}{hash_comment(t)}\n{statement.format(i=i)}\n"
                   for i, t in enumerate(texts))


@pytest.fixture(scope="module")
def make_batch(tmp_path_factory):
    d = tmp_path_factory.mktemp("make")
    texts = [t for _, t, _ in CORPUS]
    mk = "V :=\n" + _interleaved(texts, "# ", "V += ok{i}") + "all:\n\t@echo $(V)\n"
    (d / "Makefile").write_text(mk, encoding="utf-8")
    p = _run(["make", "-s", "-f", "Makefile", "all"], d)
    return p.returncode, set(p.stdout.split())


@pytest.fixture(scope="module")
def cmake_batch(tmp_path_factory):
    if not HAS_CMAKE:
        return None
    d = tmp_path_factory.mktemp("cmake")
    texts = [t for _, t, _ in CORPUS]
    script = 'set(V "")\n' + _interleaved(texts, "# ", "list(APPEND V ok{i})")
    script += 'message(STATUS "${V}")\n'
    (d / "s.cmake").write_text(script, encoding="utf-8")
    p = _run(["cmake", "-P", "s.cmake"], d)
    return p.returncode, set(p.stdout.replace("--", " ").replace(";", " ").split())


@pytest.fixture(scope="module")
def gitignore_batch(tmp_path_factory):
    if not HAS_GIT:
        return None
    d = tmp_path_factory.mktemp("gitignore")
    _run(["git", "init", "-q"], d)
    texts = [t for _, t, _ in CORPUS]
    (d / ".gitignore").write_text(_interleaved(texts, "# ", "ok{i}"), encoding="utf-8")
    paths = "".join(f"ok{i}\n" for i in range(len(texts)))
    p = _run(["git", "check-ignore", "--stdin"], d, input=paths)
    return set(p.stdout.split())


def _c_comment_check(batch: tuple[Path, bool, str], i: int, text: str,
                     kinds: frozenset[str]) -> None:
    d, ok, pre = batch
    line = c_comment(text)
    assert "\n" not in line and "\r" not in line and not line.endswith("\\")
    assert "*/" not in line and "/*" not in line and "??" not in line
    if not ok:  # attribute a failure of the batch to its string
        (d / f"s{i}.c").write_text(_c_comment_source([(i, text)]), encoding="utf-8")
        for cc in ("gcc", "clang"):
            if shutil.which(cc):
                p = _run([cc, *STRICT, "-fsyntax-only", f"s{i}.c"], d)
                assert p.returncode == 0, p.stderr
    # what the preprocessor leaves between this declaration and the previous one: nothing
    segment = pre.split(f"int regfb_ok_{i};")[0]
    if i:
        segment = segment.split(f"int regfb_ok_{i - 1};")[-1]
    assert segment.strip() == "", segment
    # printable text survives as it is (only the documented breaks differ)
    if not kinds and not re.search(r"\*/|/\*|\?\?|\\$|\t", text):
        assert line == text


def _python_checks(text: str) -> None:
    lit = py_string(text)
    assert lit.isascii() and ast.literal_eval(lit) == text
    # a string assignment (a docstring is dedented by Python 3.13; this keeps the exact value)
    ns: dict[str, Any] = {}
    exec(compile(f'X = """{py_docstring(text)}"""\n'.encode(), "<doc>", "exec"), ns)
    assert ns["X"] == text
    # the docstring of a generated function: valid source, runs nothing
    src = "def f():\n" + "\n".join(format_docstring("Doc.\n" + text, "    ")) + "\n    return 1\n"
    ns = {}
    exec(compile(src.encode(), "<doc>", "exec"), ns)
    assert ns["f"]() == 1 and ns["f"].__doc__.startswith("Doc.")
    # a # comment on the first line (where an encoding declaration would count: then "µ" would
    # not decode as one character) and between statements
    line = hash_comment(text)
    assert "\n" not in line and not line.endswith("\\")
    src = f"# {line}\nV = ['µ']\n# {line}\nV.append(2)\n"
    ns = {}
    exec(compile(src.encode("utf-8"), "<hash>", "exec"), ns)
    assert ns["V"] == ["µ", 2]


@pytest.mark.parametrize(("case", "text", "kinds"), CORPUS, ids=CORPUS_IDS)
def test_escapers(c_comment_batch, c_string_batch, make_batch, cmake_batch, gitignore_batch,
                  case, text, kinds):
    """One corpus string through every escaper, judged by the tool that reads each syntax."""
    i = CORPUS_IDS.index(case)
    # C comment: gcc and clang -Werror, and nothing left by the preprocessor
    _c_comment_check(c_comment_batch, i, text, kinds)
    # C string: the exact UTF-8 bytes, plain ASCII without trigraphs
    lit = c_string(text)
    assert lit.isascii() and "??" not in lit
    for cc, bad in c_string_batch.items():
        assert bad is not None, f"{cc} could not compile the literals"
        assert i not in bad, cc
    # Python: literals, docstrings, # comments
    _python_checks(text)
    # GNU make, cmake -P, git: the line after the comment still counts
    rc, words = make_batch
    assert rc == 0 and f"ok{i}" in words, "make"
    if cmake_batch is not None:
        rc, words = cmake_batch
        assert rc == 0 and f"ok{i}" in words, "cmake"
    if gitignore_batch is not None:
        assert f"ok{i}" in gitignore_batch, "gitignore"
    # messages: one printable line
    assert _one_line_printable(message_text(text))


def test_mathtext_labels_render(tmp_path):
    from matplotlib.figure import Figure

    for text in ("$", "$\\frac{1}{0}$ $", "a$b$c", "\\$", "$x^$"):
        fig = Figure()
        ax = fig.add_subplot()
        ax.set_xlabel(f"$x_1$ [{mathtext_text(text)}]")
        fig.savefig(io.BytesIO(), format="png")


# ----------------------------------------------------------------------------- hypothesis
_SETTINGS = settings(max_examples=150, derandomize=True, deadline=None, database=None,
                     suppress_health_check=[HealthCheck.too_slow])


@_SETTINGS
@given(st.text())
def test_property_escapers(text):
    line = c_comment(text)
    assert not re.search(r"\*/|/\*|\?\?|[\n\r\x85\u2028\u2029]|\\$", line)
    assert ast.literal_eval(py_string(text)) == text
    assert ast.literal_eval(f'"""{py_docstring(text)}"""') == text
    assert c_string(text).isascii()
    h = hash_comment(text)
    assert not re.search(r"[\n\r\x85\u2028\u2029]|\\$|coding[:=]", h)
    assert _one_line_printable(message_text(text))


@settings(max_examples=25, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=30), field=st.sampled_from(["units", "description", "key"]))
def test_property_spec_mutation(tmp_path, text, field):
    """A random string in a free-text field or a key: kept exactly, or one located line."""
    path, key, line = _hostile_spec(tmp_path, field, text)
    try:
        spec = load_spec(path)
    except SpecError as err:
        assert err.line == line or "duplicate key" in err.message, err.one_line()
        assert (err.key or "").startswith(key), err.one_line()
        assert _one_line_printable(err.one_line())
        return
    assert field != "key"  # an unknown key is never accepted
    if field == "units":
        assert spec.r.camera.units == text
    else:
        assert spec.description == text.strip()


# ----------------------------------------------------------------------------- D: end to end
#: The camera units of the payload spec: every syntax at once, one line, printable, ending in
#: a backslash. It lands in the C comments and Python docstrings that document x_meas.
PAYLOAD_UNITS = " ".join([
    "V", _C_PWN, _PY_PWN_DQ, _PY_PWN_SQ, "??/ ??=", "{{ 7*7 }}", "{% if true %}jinja{% endif %}",
    "$(shell touch /tmp/regfb_pwned_escape_make)", "${CMAKE_COMMAND}",
    "`touch /tmp/regfb_pwned_escape_sh`", "µm 🤖", "$\\frac{1}{0}$", "word\\", "\\",
])
PAYLOAD_DESCRIPTION = ("line one */ int regfb_pwn_d;\n#include <stdio.h>\n" + _PY_PWN_DQ
                       + "\n$(shell touch /tmp/regfb_pwned_escape_make) \\")
#: An expression with spacing no generated file may carry over (its text stays in the spec).
PAYLOAD_EXPRESSION = "0.7 *  cos( 0.4*t )"


@pytest.fixture(scope="module")
def payload(tmp_path_factory):
    """The Sec. 5.2 spec with the payload units, description and expression, generated by the
    command line into a fresh folder."""
    for m in MARKERS:
        if m.exists():
            m.unlink()
    d = tmp_path_factory.mktemp("payload")
    text = P52.read_text(encoding="utf-8")
    old_units = "units: V"
    assert text.count(old_units) == 2  # the model's camera and the simulated one
    text = text.replace(old_units, f"units: {_yq(PAYLOAD_UNITS)}")
    text = re.sub(r"description: >\n(  .*\n)+",
                  lambda _: f"description: {_yq(PAYLOAD_DESCRIPTION)}\n", text, count=1)
    assert text.count('"0.7*cos(0.4*t)"') == 1
    text = text.replace('"0.7*cos(0.4*t)"', _yq(PAYLOAD_EXPRESSION))
    spec_path = d / "payload.yaml"
    spec_path.write_text(text, encoding="utf-8")
    spec = load_spec(spec_path)
    assert spec.x.units == PAYLOAD_UNITS and spec.description == PAYLOAD_DESCRIPTION
    out = d / "gen"
    assert cli.main(["generate", str(spec_path), "-o", str(out)]) == 0
    # generating compiles the firmware for the Cortex-M4 report: nothing may have run
    assert not [m for m in MARKERS if m.exists()]
    return spec_path, out, spec.codegen.prefix


def test_payload_lands_only_in_comments(payload):
    """The preprocessor (which removes comments) sees none of the payload in any C file; the
    jinja syntax is text in the file, not evaluated."""
    _, out, prefix = payload
    fw_h = (out / f"{prefix}_fw.h").read_text(encoding="utf-8")
    assert "{{ 7*7 }}" in fw_h and "{% if true %}jinja{% endif %}" in fw_h
    c_files = sorted(p for p in out.rglob("*") if p.suffix in (".c", ".h"))
    assert len(c_files) >= 10
    for src in c_files:
        p = _run(["gcc", "-std=c99", "-E", "-P", f"-I{out}", f"-I{out / 'test'}",
                  f"-I{out / 'cortex_m4'}", "-DCM4_REPORT_STACK=1", str(src)], out)
        assert p.returncode == 0, (src.name, p.stderr)
        for token in ("regfb_pwn", "constructor", "jinja", "CMAKE_COMMAND", "frac{1}"):
            assert token not in p.stdout, (src.name, token)


def test_payload_description_and_expression_text_stay_out(payload):
    _, out, _ = payload
    for path in out.rglob("*"):
        if path.is_file():
            data = path.read_bytes()
            assert PAYLOAD_EXPRESSION.encode() not in data, path.name
            assert b"int regfb_pwn_d" not in data, path.name


def test_payload_compiles_strict(payload):
    """``make test-strict``: every source, gcc and clang, double and float, -Werror."""
    _, out, _ = payload
    p = _run(["make", "-s", "test-strict"], out)
    assert p.returncode == 0, p.stdout + p.stderr


def test_payload_library_and_python_modules(payload):
    """The library builds; both Python modules import (the ctypes one loads the library, so a
    constructor in it would run now), and their docstrings hold the units exactly."""
    _, out, prefix = payload
    p = _run(["make", "-s", f"build/lib{prefix}.so"], out)
    assert p.returncode == 0, p.stdout + p.stderr
    modules = {}
    for name in (prefix, f"{prefix}_ctypes"):
        src = (out / f"{name}.py").read_bytes()
        module = types.ModuleType(name)
        module.__file__ = str(out / f"{name}.py")
        exec(compile(src, module.__file__, "exec"), module.__dict__)
        assert f"[{PAYLOAD_UNITS}]" in module.controller_measured.__doc__, name
        modules[name] = module
    ct = modules[f"{prefix}_ctypes"]
    lib = ct.load(out / "build" / f"lib{prefix}.so")
    tau, _ = lib.step(lib.init(), [1.19, 1.09], [0.0, 0.0])
    assert len(tau) == 2
    # the payload changed only comments: the pure Python and the C library still agree
    args = ([1.19, 1.09], [0.1, -0.2], 0.3, list(ct.THETA_HAT0))
    for a, b in zip(modules[prefix].controller(*args), lib.controller(*args), strict=True):
        for x, y in zip(a, b, strict=True):
            assert abs(x - y) <= 1e-9 * max(1.0, abs(y))


def test_payload_simulate_and_verify(payload, tmp_path, capsys, monkeypatch):
    """``regfb simulate`` (compiles the C backend with the sampled loop and plots with the units
    in the labels) and ``regfb verify`` on the payload spec."""
    spec_path, out, _ = payload
    monkeypatch.setenv("REGFB_CACHE_DIR", str(tmp_path / "cache"))  # a fresh compile
    rc = cli.main(["simulate", str(spec_path), "--duration", "0.05", "--generated", str(out),
                   "--out", str(tmp_path / "run")])
    assert rc in (0, 1), capsys.readouterr().err  # 1: a simulation check, not an error
    assert list((tmp_path / "run").glob("*.png"))
    rc = cli.main(["verify", str(spec_path), "--samples", "20", "--generated", str(out)])
    captured = capsys.readouterr()
    assert rc == 0, captured.out + captured.err


# ----------------------------------------------------------------------------- the Python API
#: Descriptions a model may carry (not through the loader, so nothing is refused): every
#: corpus string, each as a function and as an argument description.
_API_TEXTS = [t for _, t, _ in CORPUS]


def _standin(prefix: str = "hostfb") -> Any:
    sys.path.insert(0, str(HERE))
    try:
        from test_codegen import make_model
    finally:
        sys.path.remove(str(HERE))
    model = make_model(name="escape_standin", prefix=prefix)
    ns = types.SimpleNamespace(**{f.name: getattr(model, f.name) for f in fields(model)})
    descs = {"controller": " ".join(_API_TEXTS[:20]) + '"',
             "controller.q": " ".join(_API_TEXTS[20:40]) + "\\",
             "diagnostics": " ".join(_API_TEXTS[40:]) + '"""',
             "plant.qdd": "\n".join(_API_TEXTS) + '""'}
    ns.descriptions = descs
    return ns


def test_api_descriptions_are_escaped_compiled_and_exact(tmp_path):
    model = _standin()
    out = codegen.generate(model, tmp_path / "gen")
    p = _run(["make", "-s", "all"], out)
    assert p.returncode == 0, p.stdout + p.stderr
    src = (out / "hostfb.py").read_bytes()
    module = types.ModuleType("hostfb")
    exec(compile(src, "hostfb.py", "exec"), module.__dict__)
    for func, key in (("controller", "controller"), ("diagnostics", "diagnostics"),
                      ("controller", "controller.q"), ("plant", "plant.qdd")):
        doc = getattr(module, func).__doc__
        for part in model.descriptions[key].split("\n"):  # lines of a docstring get indented
            assert part.strip() in doc, (key, part)
    ctmod = types.ModuleType("hostfb_ctypes")
    ctmod.__file__ = str(out / "hostfb_ctypes.py")
    exec(compile((out / "hostfb_ctypes.py").read_bytes(), "hostfb_ctypes.py", "exec"),
         ctmod.__dict__)
    lib = ctmod.load(out / "build" / "libhostfb.so")
    assert len(lib.controller([0.1, 0.2], [0.0, 0.0], 0.0, [0.1, 0.2, 0.3, 0.4])[0]) == 2
    for path in (out / "hostfb.h", out / "hostfb_core.h"):
        pre = _run(["gcc", "-std=c99", "-E", "-P", f"-I{out}", str(path)], out).stdout
        assert "regfb_pwn" not in pre and "constructor" not in pre


@pytest.mark.parametrize("prefix", ["math", "_x", "int", "numpy", "tower"])
def test_renderer_refuses_reserved_prefix(prefix):
    with pytest.raises(GenerationError, match="codegen.prefix"):
        codegen.render(_standin(prefix))
