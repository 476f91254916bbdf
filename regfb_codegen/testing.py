"""Helpers for a user's own test suite (pytest or plain asserts): the public face of
:mod:`regfb_codegen.checks.compare` and :mod:`regfb_codegen.model.sampling`.

>>> from regfb_codegen import load_spec, build, load_backend
>>> from regfb_codegen.testing import compare_with_symbolic, check_jacobian_fd
>>> model = build(load_spec("specs/paper_5_1_singularity.yaml"))
>>> c = load_backend(model, "c")
>>> compare_with_symbolic(model, c, "controller", samples=1000).assert_ok(1e-12)
>>> kin = model["kinematics"]
>>> check_jacobian_fd(lambda q: kin(q)[0], lambda q: kin(q)[1], [0.3, 1.2]).assert_ok(1e-6)
"""

from regfb_codegen.checks.compare import (
    Comparison,
    casadi_callable,
    central_difference,
    check_jacobian_fd,
    compare_with_symbolic,
    fd_comparison,
    relative_error,
)
from regfb_codegen.model.sampling import sample_inputs, singular_configurations

__all__ = [
    "Comparison",
    "relative_error",
    "sample_inputs",
    "singular_configurations",
    "compare_with_symbolic",
    "check_jacobian_fd",
    "fd_comparison",
    "central_difference",
    "casadi_callable",
]
