"""Joint sensing of the sampled loop (``simulation.sensing``; :mod:`regfb_codegen.run.sensing`).

Encoder quantisation within half a count, the velocity from the differences of the quantised
angle through the documented first-order filter, a delay that feeds the controller the state of
exactly k samples before, seeded white noise of the given size, and a run with every effect off
that is bit for bit the run of the spec without the key.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from regfb_codegen import build, load_spec
from regfb_codegen.core.numeric import FastFunction
from regfb_codegen.errors import SpecError
from regfb_codegen.run.sensing import JointEncoders
from regfb_codegen.run.simulation import simulate
from regfb_codegen.spec.types import JointSensing

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "specs" / "paper_5_1_singularity.yaml"
DURATION = 3.0  # s: 3,001 samples at 1 kHz, through the start on r-feedback into x-feedback


def _model(tmp_path: Path, sensing: dict | None, name: str = "sensing.yaml"):
    d = yaml.safe_load(BASE.read_text(encoding="utf-8"))
    if sensing is not None:
        d["simulation"]["sensing"] = sensing
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    return build(load_spec(p))


def _run(model):
    return simulate(model, backend="symbolic", mode="sampled", duration=DURATION)


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory):
    return _run(_model(tmp_path_factory.mktemp("plain"), None))


def test_all_off_is_bit_identical(tmp_path: Path, plain) -> None:
    """Absent, empty or all-zero sensing: the same run, bit for bit."""
    for i, sensing in enumerate(({}, {"delay_samples": 0, "noise_std": 0.0, "seed": 5})):
        res = _run(_model(tmp_path, sensing, f"off{i}.yaml"))
        for key in ("q", "qd", "theta_hat", "tau", "theta_hat_dot"):
            assert np.array_equal(getattr(res, key), getattr(plain, key)), key
        assert "q_meas" not in res.diagnostics


def test_quantisation_within_half_a_count(tmp_path: Path) -> None:
    counts = 4096
    model = _model(tmp_path, {"encoder_counts": counts})
    res = _run(model)
    assert res.metrics["success"]
    delta = 2 * math.pi / counts
    qm = res.diagnostics["q_meas"]
    err = np.abs(qm - res.q)
    assert err.max() <= delta / 2 * (1 + 1e-12)
    assert err.max() > 0.4 * delta  # the quantisation is really there
    k = qm / delta
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)  # whole counts
    # without a filter the velocity is the raw backward difference of the counts
    qdm = res.diagnostics["qd_meas"]
    np.testing.assert_allclose(qdm[1:], np.diff(qm, axis=0) * res.metrics["rate_hz"],
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(qdm[0], model.spec.simulation.qd0)
    print(f"\nencoder {counts} counts/rev: max |q_m - q| = {err.max():.3e} rad "
          f"(half a count {delta / 2:.3e}), tracking error final "
          f"{res.metrics['tracking_error_final']:.3e} m")


def test_velocity_filter() -> None:
    """The documented recursion ``v_k = v_k-1 + a (diff_k - v_k-1)``, ``a = 1 - exp(-2 pi f T)``:
    for a ramp ``q = c t`` the estimate approaches ``c`` as ``1 - (1 - a)^k``."""
    T, fc, c = 1e-3, 50.0, 0.7
    enc = JointEncoders(JointSensing(velocity_filter_hz=fc), T, np.zeros(1))
    a = 1 - math.exp(-2 * math.pi * fc * T)
    got = [enc.read(np.array([c * k * T]), np.zeros(1))[1][0] for k in range(200)]
    want = [c * (1 - (1 - a) ** k) for k in range(200)]
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13)
    # time constant 1 / (2 pi fc): 63 % after 3.18 ms
    assert got[3] / c < 1 - math.exp(-1) < got[4] / c


def test_delay_shifts_by_whole_samples(tmp_path: Path) -> None:
    """With a delay of d samples the controller at sample k is fed the state of sample k - d:
    the torque sequence is the controller on the state sequence shifted by exactly d."""
    d = 3
    model = _model(tmp_path, {"delay_samples": d})
    res = _run(model)
    ctrl = FastFunction(model.functions["controller"])
    N = res.t.size
    src = np.maximum(np.arange(N) - d, 0)
    tau = np.array([ctrl(res.q[j], res.qd[j], res.t[k], res.theta_hat[k])[0].copy()
                    for k, j in enumerate(src)])
    assert np.array_equal(tau, res.tau)
    np.testing.assert_array_equal(res.diagnostics["q_meas"], res.q[src])
    np.testing.assert_array_equal(res.diagnostics["qd_meas"], res.qd[src])
    # and not by d - 1 or d + 1
    for other in (d - 1, d + 1):
        j = np.maximum(np.arange(N) - other, 0)
        assert not np.array_equal(res.diagnostics["q_meas"], res.q[j])


def test_noise_is_seeded_white_and_of_its_size(tmp_path: Path) -> None:
    std = 1e-4
    a = _run(_model(tmp_path, {"noise_std": std, "seed": 3}, "n1.yaml"))
    b = _run(_model(tmp_path, {"noise_std": [std, std], "seed": 3}, "n2.yaml"))
    assert np.array_equal(a.tau, b.tau)  # same seed, same draws
    w = a.diagnostics["q_meas"] - a.q
    assert abs(w.std() / std - 1) < 0.05
    assert abs(np.corrcoef(w[1:, 0], w[:-1, 0])[0, 1]) < 0.06  # white: no lag-1 correlation


@pytest.mark.parametrize(("sensing", "key", "message"), [
    ({"encoder_counts": 0}, "simulation.sensing.encoder_counts",
      "1 <= encoder_counts <= 2147483648, found 0"),
    ({"encoder_counts": [4096]}, "simulation.sensing.encoder_counts", "one per joint: 2 joints"),
    ({"delay_samples": 1.5}, "simulation.sensing.delay_samples", "expected an integer"),
    ({"velocity_filter_hz": 0}, "simulation.sensing.velocity_filter_hz", "> 0, found 0"),
    ({"noise_std": [0.1, -1]}, "simulation.sensing.noise_std[1]", "noise_std >= 0"),
    ({"latency": 2}, "simulation.sensing.latency", "unknown key 'latency'"),
])
def test_sensing_errors(tmp_path: Path, sensing: dict, key: str, message: str) -> None:
    with pytest.raises(SpecError) as exc:
        _model(tmp_path, sensing)
    assert exc.value.key == key and message in str(exc.value), str(exc.value)


def test_all_off_keeps_the_c_loop(tmp_path: Path) -> None:
    """The ``c`` backend with sensing all off still runs its C loop: the run is that of the
    spec without the key, bit for bit (with an effect on, the Python loop runs and differs)."""
    gen = str(ROOT / "generated" / "paper_5_1_singularity")
    a = simulate(build(load_spec(BASE)), backend="c", mode="sampled", duration=1.0,
                 generated_dir=gen)
    b = simulate(_model(tmp_path, {"delay_samples": 0}), backend="c", mode="sampled",
                 duration=1.0, generated_dir=gen)
    for key in ("q", "qd", "theta_hat", "tau"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    c = simulate(_model(tmp_path, {"delay_samples": 1}, "d1.yaml"), backend="c",
                 mode="sampled", duration=1.0, generated_dir=gen)
    assert not np.array_equal(a.tau, c.tau)
    np.testing.assert_array_equal(c.diagnostics["q_meas"][1:], c.q[:-1])


def test_mujoco_engine_reads_the_same_encoders(tmp_path: Path) -> None:
    """MuJoCo as the plant: sensing all off is the run without the key, bit for bit, and a
    delay of d samples feeds the controller MuJoCo's state of d samples before."""
    pytest.importorskip("mujoco")
    gen = str(ROOT / "generated" / "paper_5_1_singularity")
    kw = {"engine": "mujoco", "mode": "sampled", "duration": 0.5, "generated_dir": gen}
    a = simulate(build(load_spec(BASE)), **kw)
    b = simulate(_model(tmp_path, {"noise_std": 0.0}), **kw)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.q, b.q)
    c = simulate(_model(tmp_path, {"delay_samples": 2, "encoder_counts": 65536}, "mj.yaml"),
                 **kw)
    delta = 2 * math.pi / 65536
    src = np.maximum(np.arange(c.t.size) - 2, 0)
    np.testing.assert_array_equal(c.diagnostics["q_meas"], delta * np.round(c.q[src] / delta))
