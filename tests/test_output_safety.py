"""The output folder of ``regfb generate``: files regfb did not write are never replaced or
removed (docs/output.md).

Hostile folders are built by hand here (user files, foreign and lying manifests, symlinks,
FIFOs, devices); the expected outcome is the contract of docs/output.md: a refusal with exit 2
and one line that leaves every entry as it was, or a written folder in which every file the
render does not own is byte-for-byte what it was. Most cases call
:func:`regfb_codegen.emit.codegen.write_files` on one render built once; the command line runs in a
subprocess only where exit codes, signals or concurrency are the subject.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.emit import codegen, output
from regfb_codegen.errors import GenerationError, OutputRefused, OutputWarning

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "paper_5_1_singularity.yaml"
TMP_MARKS = (".regfb-tmp", ".regfb-new-")  # names of regfb's temporaries (docs/output.md)


# --------------------------------------------------------------------------------------------
# helpers


@pytest.fixture(scope="module")
def files() -> dict[str, bytes]:
    """The render of the paper's Sec. 5.1 spec (double), built once."""
    return codegen.render(build(load_spec(str(SPEC))))


@pytest.fixture(scope="module")
def files_float() -> dict[str, bytes]:
    """The same spec rendered with ``codegen.real: float``: a different regfb folder."""
    spec = load_spec(str(SPEC))
    spec = dataclasses.replace(spec, codegen=dataclasses.replace(spec.codegen, real="float"))
    return codegen.render(build(spec))


def tree(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (symlinks not followed): kind, content or target, mode."""
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = os.lstat(p)
            rel = p.relative_to(root).as_posix()
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                out[rel] = ("file", p.read_bytes(), stat.S_IMODE(st.st_mode))
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = ("dir", stat.S_IMODE(st.st_mode))
            else:
                out[rel] = ("special", stat.S_IFMT(st.st_mode))
    return out


def regular_files(root: Path) -> dict[str, bytes]:
    return {k: v[1] for k, v in tree(root).items() if v[0] == "file"}


def temporaries(root: Path) -> list[str]:
    return sorted(k for k in tree(root) if any(m in k for m in TMP_MARKS))


def write_by_hand(root: Path, mapping: dict[str, bytes]) -> None:
    for rel, data in mapping.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)


def manifest_for(mapping: dict[str, bytes], **extra) -> bytes:
    """A regfb manifest listing ``mapping``, computed here with hashlib (not by regfb)."""
    doc = {
        "generator": "regfb_codegen",
        "files": {rel: {"sha256": hashlib.sha256(d).hexdigest(), "size": len(d)}
                  for rel, d in mapping.items()},
    }
    doc.update(extra)
    return json.dumps(doc, indent=2).encode()


def older_regfb_folder(files: dict[str, bytes]) -> dict[str, bytes]:
    """What an older regfb could have written: one file changed, three that are no longer
    generated (top level, beside current files in test/, alone in a folder of their own), and
    manifest keys this regfb does not know."""
    older = {k: v for k, v in files.items() if k != "manifest.json"}
    older["regfb_p51.c"] = b"/* regfb_p51.c as an older regfb wrote it */\n"
    older["regfb_p51_legacy.c"] = b"/* no longer generated */\n"
    older["test/legacy_vectors.h"] = b"/* no longer generated either */\n"
    older["legacy/only.c"] = b"/* alone in its folder */\n"
    older["manifest.json"] = manifest_for(older, generator_version="0.0.1",
                                          toolchain={"cc": "gcc 9"}, future=[1, 2])
    return older


def one_line(exc: BaseException) -> str:
    msg = str(exc)
    assert msg and "\n" not in msg
    return msg


def regfb(*args: str, cwd: Path | None = None, env: dict | None = None,
          timeout: float = 300) -> subprocess.CompletedProcess[str]:
    full = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    full.update(env or {})
    return subprocess.run([sys.executable, "-m", "regfb_codegen", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=full, timeout=timeout)


def assert_refused_cli(p: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("regfb: error: "), p.stderr
    assert "Traceback" not in p.stderr
    for n in needles:
        assert n in lines[0], lines[0]


# --------------------------------------------------------------------------------------------
# refusals: nothing is written, every entry stays as it was


def _cwd_with_spec(tmp, mp, files):
    work = tmp / "work"
    write_by_hand(work, {"spec.yaml": SPEC.read_bytes(), "notes.txt": b"mine\n"})
    mp.chdir(work)
    return Path("."), False, "not empty and was not generated by regfb"


def _parent_of_cwd(tmp, mp, files):
    write_by_hand(tmp / "work", {"spec.yaml": SPEC.read_bytes()})
    mp.chdir(tmp / "work")
    return Path(".."), False, "not empty"


def _home(tmp, mp, files):
    write_by_hand(tmp / "home", {".bashrc": b"export A=1\n", "thesis/ch1.tex": b"\\chapter{}\n"})
    mp.setenv("HOME", str(tmp / "home"))
    return Path(os.path.expanduser("~")), False, "not empty"


def _user_files(tmp, mp, files):
    write_by_hand(tmp / "out", {"notes.txt": b"mine\n", "src/main.c": b"int main(void){}\n",
                                ".git/config": b"[core]\n"})
    return tmp / "out", False, "no manifest.json"


def _foreign_manifest(tmp, mp, files):
    write_by_hand(tmp / "out", {"manifest.json": b'{"name": "webapp", "files": {"a.js": {}}}',
                                "a.js": b"1;\n"})
    return tmp / "out", False, 'no "generator": "regfb_codegen"'


def _other_generator(tmp, mp, files):
    write_by_hand(tmp / "out", {"manifest.json": b'{"generator": "other", "files": ["x.c"]}',
                                "x.c": b"int x;\n"})
    return tmp / "out", False, "not generated by regfb"


def _manifest_not_json(tmp, mp, files):
    write_by_hand(tmp / "out", {"manifest.json": b"\xff\xfe not json", "x.c": b"int x;\n"})
    return tmp / "out", False, "not JSON"


def _manifest_without_files(tmp, mp, files):
    write_by_hand(tmp / "out", {"manifest.json": b'{"generator": "regfb_codegen"}',
                                "x.c": b"int x;\n"})
    return tmp / "out", False, '"files" listing'


def _manifest_is_symlink(tmp, mp, files):
    write_by_hand(tmp / "elsewhere", {"manifest.json": files["manifest.json"]})
    write_by_hand(tmp / "out", {"x.c": b"int x;\n"})
    (tmp / "out" / "manifest.json").symlink_to(tmp / "elsewhere" / "manifest.json")
    return tmp / "out", False, "manifest.json is a symlink"


def _lying_manifest(rel):
    def setup(tmp, mp, files):
        write_by_hand(tmp, {"victim.txt": b"precious\n"})
        listed = {rel: b"precious\n"}
        write_by_hand(tmp / "out" / "g", {"manifest.json": manifest_for(listed)})
        return tmp / "out" / "g", False, "not a relative path inside the folder"
    return setup


def _output_is_file(tmp, mp, files):
    write_by_hand(tmp, {"report.pdf": b"%PDF-1.4\n"})
    return tmp / "report.pdf", False, "is a regular file, not a folder"


def _output_below_file(tmp, mp, files):
    write_by_hand(tmp, {"report.pdf": b"%PDF-1.4\n"})
    return tmp / "report.pdf" / "g", False, "cannot create"


def _symlink_to_file(tmp, mp, files):
    write_by_hand(tmp, {"data.csv": b"1,2\n"})
    (tmp / "link").symlink_to(tmp / "data.csv")
    return tmp / "link", False, "which is not a folder"


def _dangling_symlink(tmp, mp, files):
    (tmp / "link").symlink_to(tmp / "nowhere")
    return tmp / "link", False, "which does not exist"


def _symlink_loop(tmp, mp, files):
    (tmp / "a").symlink_to(tmp / "b")
    (tmp / "b").symlink_to(tmp / "a")
    return tmp / "a", False, "cannot be followed"


def _symlink_to_user_folder(tmp, mp, files):
    write_by_hand(tmp / "docs", {"paper.tex": b"\\begin{document}\n"})
    (tmp / "link").symlink_to(tmp / "docs")
    return tmp / "link", False, "not empty"


def _regfb_folder_listed_file_is_symlink(tmp, mp, files):
    write_by_hand(tmp, {"victim.txt": b"precious\n"})
    write_by_hand(tmp / "g", files)
    (tmp / "g" / "Makefile").unlink()
    (tmp / "g" / "Makefile").symlink_to(tmp / "victim.txt")
    return tmp / "g", False, "Makefile is a symlink, not a file regfb wrote"


def _regfb_folder_subfolder_is_symlink(tmp, mp, files):
    write_by_hand(tmp / "mine", {"keep.h": b"/* mine */\n"})
    write_by_hand(tmp / "g", files)
    shutil.rmtree(tmp / "g" / "test")
    (tmp / "g" / "test").symlink_to(tmp / "mine")
    return tmp / "g", False, "test is a symlink, not a folder"


def _regfb_folder_user_file_at_a_generated_name(tmp, mp, files):
    # a folder regfb generated from another spec: the user then wrote a file that this render
    # also writes; its content differs, so writing would destroy it
    old = {"other.c": b"int other;\n"}
    write_by_hand(tmp / "g", {**old, "manifest.json": manifest_for(old),
                              "regfb_p51_fw.c": b"/* the user's own firmware */\n"})
    return tmp / "g", False, "regfb did not write it"


def _regfb_folder_fifo_at_a_generated_name(tmp, mp, files):
    write_by_hand(tmp / "g", files)
    (tmp / "g" / "Makefile").unlink()
    os.mkfifo(tmp / "g" / "Makefile")
    return tmp / "g", False, "Makefile is a FIFO"


def _force_protected(where):
    def setup(tmp, mp, files):
        write_by_hand(tmp / "home" / "work", {"spec.yaml": SPEC.read_bytes()})
        mp.setenv("HOME", str(tmp / "home"))
        mp.chdir(tmp / "home" / "work")
        out = {"cwd": Path("."), "parent": Path(".."), "home": Path(os.path.expanduser("~")),
               "root": Path("/")}[where]
        return out, True, "--force never writes into"
    return setup


def _force_collision(tmp, mp, files):
    write_by_hand(tmp / "out", {"notes.txt": b"mine\n", "Makefile": b"all:\n\techo mine\n"})
    return tmp / "out", True, "Makefile exists and regfb did not write it"


REFUSALS = {
    "cwd_with_spec": _cwd_with_spec,
    "parent_of_cwd": _parent_of_cwd,
    "home": _home,
    "folder_with_user_files": _user_files,
    "foreign_manifest": _foreign_manifest,
    "manifest_of_another_generator": _other_generator,
    "manifest_not_json": _manifest_not_json,
    "manifest_without_files": _manifest_without_files,
    "manifest_is_a_symlink": _manifest_is_symlink,
    "manifest_lists_parent_path": _lying_manifest("../../victim.txt"),
    "manifest_lists_absolute_path": _lying_manifest("/etc/passwd"),
    "manifest_lists_dot_path": _lying_manifest("./../victim.txt"),
    "manifest_lists_empty_component": _lying_manifest("test//x.h"),
    "output_is_a_file": _output_is_file,
    "output_below_a_file": _output_below_file,
    "symlink_to_a_file": _symlink_to_file,
    "dangling_symlink": _dangling_symlink,
    "symlink_loop": _symlink_loop,
    "symlink_to_a_user_folder": _symlink_to_user_folder,
    "listed_file_is_a_symlink_out": _regfb_folder_listed_file_is_symlink,
    "generated_subfolder_is_a_symlink_out": _regfb_folder_subfolder_is_symlink,
    "user_file_at_a_generated_name": _regfb_folder_user_file_at_a_generated_name,
    "fifo_at_a_generated_name": _regfb_folder_fifo_at_a_generated_name,
    "force_at_cwd": _force_protected("cwd"),
    "force_at_parent_of_cwd": _force_protected("parent"),
    "force_at_home": _force_protected("home"),
    "force_at_root": _force_protected("root"),
    "force_collision_with_user_file": _force_collision,
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refused_and_nothing_changes(case, files, tmp_path, monkeypatch):
    out, force, needle = REFUSALS[case](tmp_path, monkeypatch, files)
    before = tree(tmp_path)
    with pytest.raises(OutputRefused) as info:
        codegen.write_files(files, out, force=force)
    assert needle in one_line(info.value)
    with pytest.raises(OutputRefused):  # the command line's pre-flight says the same
        codegen.validate_output(files, out, force=force)
    assert tree(tmp_path) == before


# --------------------------------------------------------------------------------------------
# allowed: new, empty, or regfb's folder; everything not regfb's stays


def test_new_nested_folder(files, tmp_path):
    out = codegen.write_files(files, tmp_path / "a" / "b" / "g")
    assert regular_files(out) == files
    assert sorted(os.listdir(tmp_path / "a" / "b")) == ["g"]  # no temporary sibling left


def test_empty_folder_is_written_in_place(files, tmp_path):
    (tmp_path / "g").mkdir()
    ino = os.stat(tmp_path / "g").st_ino
    codegen.write_files(files, tmp_path / "g")
    assert os.stat(tmp_path / "g").st_ino == ino  # the user's folder itself, not a swap
    assert regular_files(tmp_path / "g") == files
    assert temporaries(tmp_path) == []


def test_empty_cwd_with_dot(files, tmp_path, monkeypatch):
    (tmp_path / "g").mkdir()
    monkeypatch.chdir(tmp_path / "g")
    codegen.write_files(files, ".")
    assert regular_files(tmp_path / "g") == files
    codegen.write_files(files, ".")  # now a regfb folder: regenerating there is fine
    assert os.getcwd() == str(tmp_path / "g")


@pytest.mark.parametrize("target", ["empty", "regfb"])
def test_symlink_is_followed_never_replaced(target, files, files_float, tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    if target == "regfb":
        write_by_hand(real, files_float)
    (tmp_path / "link").symlink_to("real")
    assert codegen.write_files(files, tmp_path / "link") == real.resolve()
    assert os.readlink(tmp_path / "link") == "real"
    assert regular_files(real) == files


def test_regeneration_keeps_user_files_and_removes_stale_regfb_files(files, tmp_path):
    out = tmp_path / "g"
    older = older_regfb_folder(files)
    write_by_hand(out, older)
    user = {
        "notes.txt": b"my notes\n",
        "test/my_test.c": b"int t;\n",  # beside generated files in a generated folder
        "legacy/mine.txt": b"beside a file no longer generated\n",
        "build/libregfb_p51.a": b"!<arch>\n",  # build products of the generated Makefile
        "__pycache__/regfb_p51.cpython-311.pyc": b"\x00pyc",
        ".git/HEAD": b"ref: refs/heads/main\n",
    }
    write_by_hand(out, user)
    os.chmod(out / "notes.txt", 0o600)
    before = tree(out)
    codegen.write_files(files, out)
    after = tree(out)
    for rel in user:  # byte for byte, mode too
        assert after[rel] == before[rel]
    assert regular_files(out) == {**files, **user}  # stale regfb files gone, nothing else
    assert "legacy" in after  # kept: a user file is still in it
    assert temporaries(tmp_path) == []
    assert codegen.write_files(files, out) == out.resolve()  # idempotent


def test_stale_file_alone_in_its_folder_goes_with_the_folder(files, tmp_path):
    out = tmp_path / "g"
    write_by_hand(out, older_regfb_folder(files))
    codegen.write_files(files, out)
    assert not (out / "legacy").exists() and not (out / "regfb_p51_legacy.c").exists()
    assert not (out / "test" / "legacy_vectors.h").exists()


def test_stale_file_edited_by_the_user_is_kept_with_a_warning(files, tmp_path):
    out = tmp_path / "g"
    write_by_hand(out, older_regfb_folder(files))
    (out / "regfb_p51_legacy.c").write_bytes(b"/* edited by hand since */\n")
    with pytest.warns(OutputWarning, match="regfb_p51_legacy.c: no longer generated, but kept"):
        codegen.write_files(files, out)
    assert (out / "regfb_p51_legacy.c").read_bytes() == b"/* edited by hand since */\n"


def test_manifest_claiming_a_user_file_does_not_delete_it(files, tmp_path):
    """A manifest that lists a user's file (wrong hash) cannot make regfb delete it."""
    out = tmp_path / "g"
    write_by_hand(out, files)
    doc = json.loads(files["manifest.json"])
    doc["files"]["thesis.tex"] = {"sha256": "0" * 64, "size": 9}
    (out / "manifest.json").write_text(json.dumps(doc))
    (out / "thesis.tex").write_bytes(b"my work\n")
    with pytest.warns(OutputWarning, match="thesis.tex"):
        codegen.write_files(files, out)
    assert (out / "thesis.tex").read_bytes() == b"my work\n"


def test_up_to_date_folder_is_not_touched(files, tmp_path):
    out = codegen.write_files(files, tmp_path / "g")
    stamps = {p: os.lstat(p).st_mtime_ns for p in out.rglob("*")}
    time.sleep(0.01)
    codegen.write_files(files, out)
    assert {p: os.lstat(p).st_mtime_ns for p in out.rglob("*")} == stamps


def test_force_adds_beside_foreign_files(files, tmp_path):
    user = {"notes.txt": b"mine\n", "Makefile": files["Makefile"]}  # identical: not destroyed
    write_by_hand(tmp_path / "out", user)
    before = tree(tmp_path / "out")
    codegen.write_files(files, tmp_path / "out", force=True)
    assert regular_files(tmp_path / "out") == {**files, **user}
    assert tree(tmp_path / "out")["notes.txt"] == before["notes.txt"]
    codegen.write_files(files, tmp_path / "out")  # recognised as regfb's from now on


def test_write_failure_leaves_regfb_folder_as_it_was(files, files_float, tmp_path, monkeypatch):
    out = tmp_path / "g"
    write_by_hand(out, files_float)
    write_by_hand(out, {"notes.txt": b"mine\n"})
    before = tree(tmp_path)
    real = output._write_file
    calls = []

    def failing(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device (simulated)")
        real(path, data)

    monkeypatch.setattr(output, "_write_file", failing)
    with pytest.raises(GenerationError, match="No space left"):
        codegen.write_files(files, out)
    assert tree(tmp_path) == before


def test_write_failure_in_a_new_folder_leaves_nothing(files, tmp_path, monkeypatch):
    def failing(path, data):
        raise OSError(5, "Input/output error (simulated)")

    monkeypatch.setattr(output, "_write_file", failing)
    with pytest.raises(GenerationError):
        codegen.write_files(files, tmp_path / "new" / "deeper" / "g")
    assert os.listdir(tmp_path) == []  # the parents it created are gone too


# --------------------------------------------------------------------------------------------
# --check: never reads anything but regular files, at most their expected size


def _run_bounded(fn, timeout=20.0):
    result: list = []
    t = threading.Thread(target=lambda: result.append(fn()), daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), "check hung"
    return result[0]


CHECK_CASES = {
    "fifo_at_generated_name": ("Makefile", "fifo", "changed: Makefile (a FIFO, not a regular file)"),
    "fifo_extra": ("pipe", "fifo", "extra: pipe (FIFO)"),
    "dev_zero_at_generated_name": ("regfb_p51.c", "zero", "changed: regfb_p51.c (a symlink, not a regular file)"),
    "dev_zero_extra": ("zero", "zero", "extra: zero (symlink)"),
    "symlink_to_folder_extra": ("etc", "etcdir", "extra: etc (symlink)"),
    "huge_sparse_file_at_generated_name": ("regfb_p51_core.c", "sparse", "changed: regfb_p51_core.c"),
}


@pytest.mark.parametrize("case", sorted(CHECK_CASES))
def test_check_hostile_entries(case, files, tmp_path):
    rel, kind, expected = CHECK_CASES[case]
    out = tmp_path / "g"
    write_by_hand(out, files)
    p = out / rel
    if p.exists():
        p.unlink()
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "zero":
        p.symlink_to("/dev/zero")
    elif kind == "etcdir":
        p.symlink_to("/etc")
    else:
        with open(p, "wb") as fh:
            fh.truncate(64 * 2**30)  # 64 GiB, sparse: reading it would exhaust memory
    assert _run_bounded(lambda: output.differences(files, out)) == [expected]


def test_check_on_the_command_line_with_fifo_and_dev_zero(files, tmp_path):
    out = tmp_path / "g"
    write_by_hand(out, files)
    os.mkfifo(out / "pipe")
    (out / "zero").symlink_to("/dev/zero")
    (out / "regfb_p51.h").unlink()
    (out / "regfb_p51.h").symlink_to("/dev/zero")
    p = regfb("generate", "--check", str(SPEC), "-o", str(out), timeout=120)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "  extra: pipe (FIFO)" in p.stdout and "  extra: zero (symlink)" in p.stdout
    assert "  changed: regfb_p51.h (a symlink, not a regular file)" in p.stdout


# --------------------------------------------------------------------------------------------
# the command line: exit 2 and one line; several specs refused before any folder is written


def test_cli_dot_in_the_spec_folder(tmp_path):
    shutil.copy(SPEC, tmp_path / "spec.yaml")
    before = tree(tmp_path)
    assert_refused_cli(regfb("generate", "spec.yaml", "-o", ".", cwd=tmp_path), "not empty")
    assert tree(tmp_path) == before


def test_cli_force_at_home(tmp_path):
    home = tmp_path / "home"
    write_by_hand(home, {".profile": b"x\n"})
    shutil.copy(SPEC, tmp_path / "spec.yaml")
    before = tree(tmp_path)
    env = {"HOME": str(home), "REGFB_CACHE_DIR": os.environ.get(
        "REGFB_CACHE_DIR", str(Path.home() / ".cache" / "regfb"))}
    p = regfb("generate", "--force", "spec.yaml", "-o", str(home), cwd=tmp_path, env=env)
    assert_refused_cli(p, "--force never writes into the home folder")
    assert tree(tmp_path) == before


def test_cli_several_specs_refused_before_writing_any(tmp_path):
    shutil.copy(SPEC, tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text(SPEC.read_text().replace(
        "name: paper_5_1_singularity", "name: second", 1))
    write_by_hand(tmp_path / "out" / "second", {"mine.txt": b"mine\n"})
    before = tree(tmp_path)
    p = regfb("generate", "a.yaml", "b.yaml", "-o", "out", cwd=tmp_path)
    assert_refused_cli(p, "second is not empty")
    assert tree(tmp_path) == before  # out/paper_5_1_singularity was not written either


# --------------------------------------------------------------------------------------------
# signals and concurrency


def _default_sigint() -> None:
    """In the child: SIGINT as in a terminal, even when the tests run with it ignored (a
    background job), so that Python installs its KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_temporary(root: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"regfb exited before writing: {proc.communicate()}")
        if temporaries(root):
            return
        time.sleep(0.01)
    raise AssertionError("no temporary file appeared")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("existing", [True, False], ids=["regeneration", "new_folder"])
def test_signal_mid_write_leaves_no_trace(sig, existing, files_float, tmp_path):
    out = tmp_path / "parent" / "g"
    if existing:
        write_by_hand(out, files_float)  # the float render; the run below writes double
        write_by_hand(out, {"notes.txt": b"mine\n"})
    before = tree(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(ROOT), REGFB_TEST_WRITE_DELAY="0.5")
    proc = subprocess.Popen([sys.executable, "-m", "regfb_codegen", "generate", str(SPEC), "-o",
                             str(out)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        _wait_for_temporary(tmp_path, proc)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGINT:
        assert proc.returncode == 130, stderr
        assert stderr.strip().startswith("regfb: interrupted") and "Traceback" not in stderr
    else:
        assert proc.returncode == -signal.SIGTERM, stderr  # terminated by the signal, as asked
    assert "generated" not in stdout
    assert tree(tmp_path) == before  # no temporaries, no created parents, previous folder intact


@pytest.mark.parametrize("existing", [False, True], ids=["new_folder", "regeneration"])
def test_two_concurrent_runs(existing, files, files_float, tmp_path):
    out = tmp_path / "g"
    if existing:
        write_by_hand(out, files_float)
    env = dict(os.environ, PYTHONPATH=str(ROOT), REGFB_TEST_WRITE_DELAY="0.02")
    cmd = [sys.executable, "-m", "regfb_codegen", "generate", str(SPEC), "-o", str(out)]
    procs = [subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (_, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err
    assert regular_files(out) == files  # what one run writes, nothing else
    assert sorted(os.listdir(tmp_path)) == ["g"]


def test_concurrent_runs_of_two_renders_give_one_of_them(files, files_float, tmp_path):
    """A double and a float run into the same regfb folder: the lock serialises them, so the
    folder is exactly one of the two renders, never a mix of their files and manifests."""
    out = tmp_path / "g"
    write_by_hand(out, older_regfb_folder(files))
    env = dict(os.environ, PYTHONPATH=str(ROOT), REGFB_TEST_WRITE_DELAY="0.05")
    cmd = [sys.executable, "-m", "regfb_codegen", "generate", str(SPEC), "-o", str(out)]
    procs = [subprocess.Popen(cmd + extra, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for extra in ([], ["--real", "float"])]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (_, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err
    assert regular_files(out) in (files, files_float)


def test_a_run_waits_for_the_lock_on_the_parent_folder(files, tmp_path):
    import fcntl

    fd = os.open(tmp_path, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as another regfb generate writing into tmp_path would
    try:
        t = threading.Thread(target=codegen.write_files, args=(files, tmp_path / "g"), daemon=True)
        t.start()
        t.join(0.8)
        assert t.is_alive() and os.listdir(tmp_path) == []  # waiting, nothing written yet
    finally:
        os.close(fd)
    t.join(30)
    assert not t.is_alive() and regular_files(tmp_path / "g") == files
