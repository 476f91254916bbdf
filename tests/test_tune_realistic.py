"""``regfb tune`` on the realistic plant of Sec. 5.1 (MuJoCo with friction, armature, torque
limits, encoders and delay): a trial's runs on a Dask LocalCluster with two workers are the runs
``regfb simulate`` makes of the same spec, its ±30 % plants written out by hand."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from regfb_codegen.cli import main
from regfb_codegen.tools.tune import TuneSettings, run_tune

ROOT = Path(__file__).resolve().parents[1]
REALISTIC = ROOT / "specs" / "paper_5_1_realistic.yaml"
PRINTED = ROOT / "tests" / "tune_specs" / "paper_5_1_realistic_printed.yaml"

#: The spec's plant links, and the same links with the model's mass and inertia (robot.links:
#: 1.6 kg, 0.020 kg m^2; 0.8 kg, 0.010 kg m^2) times 0.7 and 1.3, the plant's centres of mass.
PLANT = """    links:
      - {mass: 1.92, com: [0.19, 0.0], inertia: 0.024}
      - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}
"""
SCALED = {
    "q0, links x0.7": """    links:
      - {mass: 1.12, com: [0.19, 0.0], inertia: 0.014}
      - {mass: 0.56, com: [0.17, 0.01], inertia: 0.007}
""",
    "q0, links x1.3": """    links:
      - {mass: 2.08, com: [0.19, 0.0], inertia: 0.026}
      - {mass: 1.04, com: [0.17, 0.01], inertia: 0.013}
""",
}


def _simulate(path: Path, duration: float, capsys: pytest.CaptureFixture[str],
              out: Path) -> dict:
    capsys.readouterr()
    main(["simulate", str(path), "--duration", str(duration), "--json", "--no-plot",
          "--no-csv", "--out", str(out)])
    return json.loads(capsys.readouterr().out)


def test_a_trial_on_mujoco_is_regfb_simulate_of_its_spec(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    pytest.importorskip("optuna")
    pytest.importorskip("distributed")
    pytest.importorskip("mujoco")
    duration = 2.0
    settings = TuneSettings(trials=1, seed=0, duration=duration, lint_samples=0,
                            final_lint_samples=0, screen=0.0)
    folder = tmp_path / "search"
    rep = run_tune(REALISTIC, tmp_path / "tuned.yaml", folder, settings, workers=2)
    assert rep["engine"] == "mujoco" and rep["trials"] == 1 and not rep["tuned"]
    trial0 = json.loads((folder / "trials.jsonl").read_text().splitlines()[0])
    runs = {r["label"]: r for r in trial0["runs"]}  # the search's trial, on a Dask worker
    series = {r["label"]: r for r in json.loads((folder / "report.json").read_text())
              ["before_runs"]}
    assert set(runs) == {"q0, plant", "q0, links x0.7", "q0, links x1.3"} == set(series)
    text = REALISTIC.read_text()
    assert text.count(PLANT) == 1
    specs = {"q0, plant": REALISTIC}
    for label, links in SCALED.items():
        specs[label] = tmp_path / f"{label.split()[-1]}.yaml"
        specs[label].write_text(text.replace(PLANT, links))
    finals = []
    for label, path in specs.items():
        m = _simulate(path, duration, capsys, tmp_path / label.split()[-1])
        assert m["engine"] == "mujoco"
        r = runs[label]
        assert r["error"] == pytest.approx(m["tracking_error_max_last_period"], rel=1e-9)
        assert r["torque_max"] == pytest.approx(m["torque_max"], rel=1e-9)
        assert r["saturated_fraction"] == 0 and m.get("torque_saturated_samples", 0) == 0
        assert series[label]["torque_max"] == pytest.approx(m["torque_max"], rel=1e-9)
        finals.append(m["tracking_error_final"])
    # the three plants are three different runs: their errors at 2 s differ
    assert len({round(v, 12) for v in finals}) == 3
    after = json.loads((folder / "report.json").read_text())["before"]
    assert after["worst_error"] == pytest.approx(max(r["error"] for r in runs.values()), rel=1e-12)


def test_the_printed_gains_are_screened_on_regfb_s_plant(tmp_path: Path) -> None:
    """The screen: a trial whose lean C run (regfb's plant, no encoders) errs above the screen
    is scored on that run alone and MuJoCo is not run."""
    pytest.importorskip("optuna")
    pytest.importorskip("mujoco")
    settings = TuneSettings(trials=1, seed=0, duration=1.0, lint_samples=0,
                            final_lint_samples=0, screen=30.0)
    rep = run_tune(PRINTED, tmp_path / "tuned.yaml", tmp_path / "s", settings, workers=0)
    trial0 = json.loads((tmp_path / "s" / "trials.jsonl").read_text().splitlines()[0])
    assert trial0["screened"] and len(trial0["runs"]) == 1
    assert "screen" in trial0["runs"][0]["label"]
    # the largest error of the first second is the one at the start (-0.05, 0.72) m, outside the
    # weight region (|p| = 0.72 m > c = 0.6 m: w = 0, Eq. A.2), so x_d = p_c = (-0.35, 0.13) m
    start = ((-0.05 + 0.35) ** 2 + (0.72 - 0.13) ** 2) ** 0.5
    assert trial0["runs"][0]["error"] == pytest.approx(start, rel=1e-6)
    assert trial0["runs"][0]["error"] > 30 * rep["bound"]
    # the report's before row ran the whole robustness set on MuJoCo (no screen)
    assert len(rep["before_runs"]) == 3 and not any("screen" in r["label"]
                                                    for r in rep["before_runs"])
