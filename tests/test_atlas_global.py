"""The Sec. 5.1 variant ``specs/paper_5_1_global.yaml`` (README, "Global convergence, measured"):
starts of the 256-start atlas (default seed) that the printed spec loses and the variant wins.

Independent of the atlas's own bookkeeping: the printed spec's sampled loop is run here and must
stop on a non-finite torque (two starts whose own T rho(dq_r/dq) exceeds the lint's threshold,
one where det B <= 0), and the variant's 60 s run from the same start must end within the
spec's 1 mm over its whole last period.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.checks.lint.conditions.sampled_loop import RHO_MAX
from regfb_codegen.run.backends import load_backend
from regfb_codegen.run.lean import lean_run
from regfb_codegen.tools.atlas.classify import classify
from regfb_codegen.tools.atlas.worker import _rho_end

ROOT = Path(__file__).resolve().parent.parent
#: (run of the atlas, q0, what stops the printed spec)
STARTS = [(81, (-0.6402088222386126, -1.9523257305231279), "sampled_loop"),
          (62, (-0.2750086973646755, 0.6437912277344666), "sampled_loop"),
          (19, (0.19497284131001447, -2.554954937591356), "det_B")]


@pytest.fixture(scope="module")
def models():
    out = {}
    for name in ("paper_5_1_singularity", "paper_5_1_global"):
        m = build(load_spec(str(ROOT / "specs" / f"{name}.yaml")))
        out[name] = (m, load_backend(m, "c"))
    return out


@pytest.mark.parametrize("run,q0,cause", STARTS, ids=[str(s[0]) for s in STARTS])
def test_a_start_the_printed_spec_loses_converges_on_the_variant(models, run, q0, cause):
    m, b = models["paper_5_1_singularity"]
    lost = lean_run(m, b, q0, duration=15.0)  # the stops: 0.67, 12.5, 0.09 s
    assert classify(m, lost, 1e-3)["outcome"] == "diverged"
    if cause == "sampled_loop":
        assert lost["det_B_min"] > 0.05 and _rho_end(m, q0, lost) > RHO_MAX
    else:
        assert lost["det_B_min"] <= 0.05
    g, bg = models["paper_5_1_global"]
    won = lean_run(g, bg, q0, duration=60.0)
    assert classify(g, won, 1e-3)["outcome"] == "converged"
    assert won["tracking_error_max_last_period"] <= 1e-3
    assert np.isfinite(won["det_B_min"]) and won["det_B_min"] > 0.05
