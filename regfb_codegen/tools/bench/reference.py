"""The hand-written NumPy reference of the Sec. 5.1 law
(:mod:`regfb_codegen.checks.numpy_reference`, loaded from its file as an independent module) and
the states it is checked at.

:data:`REFERENCE_PATH` is read here at every :func:`load_reference` call: patch it in this module
(``regfb_codegen.tools.bench.reference``) to point the bench elsewhere."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from regfb_codegen.errors import GenerationError
from regfb_codegen.tools.bench.common import SIM_RATE_HZ, load_py

__all__ = ["REFERENCE_PATH", "REFERENCE_MISSING", "NUMPY_REFERENCE_TOLERANCE", "load_reference",
           "trajectory_states"]

#: Where the hand-written NumPy reference lives (a module of the package, shipped in the wheel;
#: it imports nothing from regfb_codegen).
REFERENCE_PATH = Path(__file__).resolve().parents[2] / "checks" / "numpy_reference.py"

#: Max normwise relative difference allowed between the NumPy reference and the generated code.
#: The reference differentiates q_r-dot by a complex step (exact to rounding), so only rounding
#: differences remain: measured 1.5e-12 at 20,000 random states of the 5.1 spec.
NUMPY_REFERENCE_TOLERANCE = 1e-9

#: ``skipped`` reason of a NumPy reference that could not be found or loaded (not a spec it does
#: not cover): the benchmark then fails its checks.
REFERENCE_MISSING = "the NumPy reference cannot be loaded"


def load_reference(spec_path: Path) -> tuple[Any, str | None]:
    """``(NumpyReference(spec_path), None)``, or ``(None, why)`` when the spec is not covered
    (``why`` starts with "not covered") or the module is missing (:data:`REFERENCE_MISSING`)."""
    if not REFERENCE_PATH.is_file():
        return None, f"{REFERENCE_MISSING}: {REFERENCE_PATH} not found"
    try:
        mod = load_py(REFERENCE_PATH, "regfb_bench_numpy_reference")
    except (ImportError, OSError, SyntaxError, GenerationError) as e:
        return None, f"{REFERENCE_MISSING}: {type(e).__name__}: {e}"
    try:
        return mod.NumpyReference(spec_path), None
    except mod.UnsupportedSpec as e:
        return None, f"not covered by the NumPy reference: {e}"
    except (KeyError, TypeError, ValueError) as e:
        return None, f"not covered by the NumPy reference: {type(e).__name__}: {e}"


def trajectory_states(model: Any, duration: float) -> list[list[np.ndarray]]:
    """Controller inputs along a sampled run of the symbolic backend (every 20th sample)."""
    from regfb_codegen.run.simulation import simulate

    res = simulate(model, backend="symbolic", mode="sampled", duration=duration,
                   rate_hz=SIM_RATE_HZ)
    out = []
    for k in range(0, res.t.size, 20):
        out.append([res.q[k].copy(), res.qd[k].copy(), np.array([res.t[k]]),
                    res.theta_hat[k].copy()])
    return out
