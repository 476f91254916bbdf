"""``regfb tune``: the tuned file keeps the original's bytes, a short real search on a Dask
LocalCluster improves the paper's printed gains of Sec. 5.1, a resumed search continues the
study, bad input is refused in one line."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen.cli import main
from regfb_codegen.load import load_spec
from regfb_codegen.tools.tune import TuneSettings, run_tune
from regfb_codegen.tools.tune.yamledit import read_tree, tunables, write_tuned

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "tests" / "tune_specs"
PRINTED = HERE / "paper_5_1_printed.yaml"
ARM2 = HERE / "arm2_reach.yaml"


def _line_of(text: str, pattern: str) -> int:
    """0-based line of the only match of ``pattern`` (found without ruamel)."""
    hits = [i for i, line in enumerate(text.splitlines()) if re.search(pattern, line)]
    assert len(hits) == 1, (pattern, hits)
    return hits[0]


def test_round_trip_keeps_every_other_byte(tmp_path: Path) -> None:
    text, tree = read_tree(ARM2)
    names = {t.name for t in tunables(tree)}
    assert {"controller.k_p", "controller.K_s", "adaptation.L_d", "regions.desired.task.k_T",
            "regions.reaching.external.0.k_r", "regions.desired.internal.0.k_c"} <= names
    new_values = {"controller.k_p": 0.25, "controller.K_s": 0.03,
                  "regions.reaching.external.0.k_r": 2500.0, "regions.desired.task.k_T": 42.0,
                  "regions.desired.internal.0.k_c": 190.0}
    out = tmp_path / "tuned.yaml"
    new = write_tuned(text, tree, new_values, out)
    changed = {_line_of(text, r"^\s*k_p:"), _line_of(text, r"^\s*K_s:"),
               _line_of(text, r"center: 0, half_width: 0.55, k_r: 100"),
               _line_of(text, r"^\s*k_T:"), _line_of(text, r"^\s*k_c:")}
    old_lines, new_lines = text.splitlines(keepends=True), new.splitlines(keepends=True)
    assert len(old_lines) == len(new_lines)
    differ = {i for i, (a, b) in enumerate(zip(old_lines, new_lines, strict=True)) if a != b}
    assert differ == changed
    for i in changed:  # the line up to the value is kept, a comment says it was tuned
        assert "# tuned (was " in new_lines[i]
        assert new_lines[i].split(":")[0] == old_lines[i].split(":")[0]
    assert "0.03, 0.03]  # tuned (was 0.01, 0.01)" in new
    spec = load_spec(out)  # the loader (PyYAML), not ruamel, reads the new values
    assert spec.controller.k_p == pytest.approx(0.25)
    assert tuple(spec.controller.K_s) == pytest.approx((0.03, 0.03))
    assert spec.features[0].task.k_T == pytest.approx(42.0)
    # a changed line that had a comment keeps its text after the note
    text2, tree2 = read_tree(PRINTED)
    new2 = write_tuned(text2, tree2, {"regions.desired.task.k_T": 18.0})
    i = _line_of(text2, r"^\s*k_T:")
    assert new2.splitlines()[i].endswith("k_T: 18.0                  # tuned (was 60); k_T1 as "
                                         "printed")
    assert [a for k, a in enumerate(text2.splitlines()) if k != i] == \
        [b for k, b in enumerate(new2.splitlines()) if k != i]


def test_short_tune_on_dask_improves_a_bad_gain_and_resumes(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    pytest.importorskip("distributed")
    # the 2-link arm with a deliberately soft task region: k_T = 60 instead of the user's 600
    text = ARM2.read_text()
    assert text.count("      k_T: 600\n") == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("      k_T: 600\n", "      k_T: 60\n"))
    settings = TuneSettings(trials=3, seed=0, span=20.0, duration=40.0, mass=0.0,
                            lint_samples=0, final_lint_samples=0, gains=("k_T",))
    folder = tmp_path / "search"
    out = tmp_path / "tuned.yaml"
    rep = run_tune(bad, out, folder, settings, workers=2)
    log = [json.loads(line) for line in (folder / "trials.jsonl").read_text().splitlines()]
    assert len(log) == 3 and rep["trials"] == 3
    assert {r["number"]: r for r in log}[0]["params"] == {"regions.desired.task.k_T": 60.0}
    assert rep["tuned"]
    tuned_kT = rep["values"]["regions.desired.task.k_T"]
    assert tuned_kT != 60.0
    # the tuned file, simulated on its own by `regfb simulate`'s loop
    from regfb_codegen.model.build import build
    from regfb_codegen.run.backends import load_backend
    from regfb_codegen.run.simulation import simulate

    def error(path: Path) -> float:
        model = build(load_spec(path))
        res = simulate(model, backend=load_backend(model, "c"), mode="sampled", duration=40.0)
        return float(res.metrics["tracking_error_max_last_period"])

    e_bad, e_tuned = error(bad), error(out)
    assert load_spec(out).features[0].task.k_T == pytest.approx(tuned_kT, rel=1e-3)
    assert e_tuned < e_bad / 2
    assert rep["after"]["worst_error"] == pytest.approx(e_tuned, rel=1e-2)
    assert (folder / "convergence.png").stat().st_size > 0
    assert (folder / "errors.png").stat().st_size > 0
    conv = [v for _n, v in rep["best_so_far"]]
    assert conv == sorted(conv, reverse=True)  # best so far never rises
    # resume: the 3 trials are kept (same parameters), one more is run, in this process
    rep2 = run_tune(bad, out, folder, TuneSettings(**{**settings.__dict__, "trials": 4}),
                    workers=0, resume=True)
    log2 = [json.loads(line) for line in (folder / "trials.jsonl").read_text().splitlines()]
    assert rep2["trials"] == 4 and len(log2) == 4
    assert [r["params"] for r in log2[:3]] == [r["params"] for r in log]
    assert rep2["after"]["worst_error"] <= rep["after"]["worst_error"] * (1 + 1e-9)
    assert np.isfinite(rep2["after"]["worst_error"])


@pytest.mark.parametrize("argv, needle", [
    (["tune", "missing.yaml", "-o", "t.yaml"], "missing.yaml"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--trials", "0"], "--trials"),
    (["tune", str(PRINTED), "-o", str(PRINTED)], "overwrite"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--mass", "1.5"], "--mass"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--span", "0.5"], "--span"),
    (["tune", str(PRINTED), "-o", "no/such/dir/t.yaml"], "does not exist"),
    (["tune", str(PRINTED)], "-o"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--screen", "-1"], "--screen"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--verify-duration", "0"], "--verify-duration"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--timeout", "-5"], "--timeout"),
    (["tune", str(PRINTED), "-o", "t.yaml", "--verify", "0"], "--verify"),
])
def test_bad_input_is_one_line(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str],
                               tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err


def _record(number: int, errors_m: list[float], sat: list[float], jump: float = 0.0,
            failed: bool = False) -> dict[str, object]:
    """A trial result as :func:`regfb_codegen.tools.tune.evaluate.evaluate` logs it, by hand."""
    runs = [{"label": f"run {i}", "error": e, "failed": failed, "saturated_fraction": s,
             "torque_max_jump": jump, "torque_max": 10.0, "t_converge": 5.0}
            for i, (e, s) in enumerate(zip(errors_m, sat, strict=True))]
    return {"number": number, "status": "failed" if failed else "ok", "runs": runs,
            "violations": [], "params": {"controller.k_p": float(number + 2)}}


def test_a_near_limit_trial_ranks_above_a_stall_and_is_never_accepted() -> None:
    from regfb_codegen.tools.tune.evaluate import accepted, rescore
    from regfb_codegen.tools.tune.tune import _candidates

    bound = 1e-3
    # 0.92 / 0.50 / 0.80 mm, at the 20 N m limit on 0.25 % of the samples (the start's transient)
    near = _record(3, [0.92e-3, 0.50e-3, 0.80e-3], [0.0025, 0.0024, 0.0027])
    stall = _record(7, [0.44, 0.44, 0.44], [0.0, 0.0, 0.0])  # 0.44 m off the circle, no limit
    clean = _record(9, [1.4e-3, 1.4e-3, 1.5e-3], [0.0, 0.0, 0.0])
    failed = _record(11, [float("nan")], [0.0], failed=True)
    s_near, s_stall, s_clean = (rescore(r, bound) for r in (near, stall, clean))
    # the stall scores log10(440) = 2.64 with no penalty; the near-limit trial ranks above it
    assert s_stall == pytest.approx(np.log10(440.0))
    assert s_near < s_stall < rescore(failed, bound)
    # a clean 1.4-1.5 mm result still ranks above the one at the limit
    assert s_clean < s_near
    # more samples at the limit rank lower, graded
    worse = _record(4, [0.92e-3, 0.50e-3, 0.80e-3], [0.01, 0.0, 0.0])
    assert s_near < rescore(worse, bound) < rescore(failed, bound) + 3.0
    # the result is never one with a sample at a limit, even when it ranks best
    assert not accepted(near) and accepted(clean) and not accepted(failed)
    assert not accepted({**stall, "screened": True})  # the screen's run alone: not a result
    best_sat = _record(5, [0.1e-3] * 3, [1e-5, 0.0, 0.0])
    assert rescore(best_sat, bound) < s_clean
    results = {r["number"]: r for r in (near, stall, clean, best_sat)}
    cands, _ = _candidates(Path("unused.yaml"), "", None, results, bound,
                           {"controller.k_p": 1.0}, TuneSettings(final_lint_samples=0))
    assert [c["number"] for c in cands] == [9]


def test_torque_jump_above_the_spec_s_bound_is_a_graded_penalty() -> None:
    from regfb_codegen.tools.tune.evaluate import rescore

    bound, limit = 1e-3, 1.0
    calm = _record(1, [0.9e-3] * 3, [0.0] * 3, jump=0.31)   # the hand-set gains' 0.31 N m
    chatter = _record(2, [0.9e-3] * 3, [0.0] * 3, jump=9.5)  # the earlier tuned gains' 9.5 N m
    worse = _record(3, [0.9e-3] * 3, [0.0] * 3, jump=11.2)
    # below the bound, and without a bound, no penalty: the error's log alone
    assert rescore(calm, bound, limit) == pytest.approx(np.log10(0.9))
    assert rescore(chatter, bound) == pytest.approx(np.log10(0.9))
    assert rescore(calm, bound, limit) < rescore(chatter, bound, limit) < rescore(worse, bound,
                                                                                  limit)
    # graded, not a failure: a chattering 0.9 mm trial ranks above a 0.44 m stall
    assert rescore(worse, bound, limit) < rescore(_record(4, [0.44] * 3, [0.0] * 3), bound, limit)
