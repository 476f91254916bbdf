"""The frozen model: stage 2 of the pipeline (spec -> **model** -> generated files).

:func:`regfb_codegen.build` turns a :class:`~regfb_codegen.spec.Spec` into a :class:`Model`, a
frozen object holding named CasADi functions whose inputs and outputs are named (``name_in()``,
``name_out()``). Every later stage (codegen, simulation, verification) takes the model.

Function contract (sizes: n joints, nx = dim x, nr = dim r, p = number of base parameters,
m feature points, ns = number of standard inertial parameters = 4 per link):

============== ===================================== =============================================
name           inputs                                outputs
============== ===================================== =============================================
controller     q[n], qd[n], t[1], theta_hat[p]        tau[n], theta_hat_dot[p]          (54), (55)
diagnostics    q[n], qd[n], t[1], theta_hat[p],       x[nx], x_d[nx], x_d_nominal[nx], w[m],
               theta[p]                               de_x[nx], de_r[nr], s[n], qd_r[n], V[1],
                                                      Vdot[1], r_active[1], x_active[1], det_B[1]
plant          q[n], qd[n], tau[n], pi[ns]            qdd[n]          forward dynamics of (1)
kinematics     q[n]                                   x[nx], J_x[nx x n], r[nr], J_r[nr x n]
potential_r    r[nr]                                  P_R[1], de_r[nr]                  (32), (33)
potential_x    x[nx], x_d[nx]                         P_D[1], de_x[nx]                  (40), (41)
weight         x[nx]                                  w[m], dw_dx[m x nx]               (A.1)
desired        x[nx], t[1]                            x_d[nx], x_d_nominal[nx], A[nx x nx], xd_f[nx]
qd_ref         q[n], t[1]                             qd_r[n]                           (53)
qdd_ref        q[n], qd[n], t[1]                      qdd_r[n]            by AD of (53)
regressor      q[n], qd[n], qd_r[n], qdd_r[n]         Y[n x p]                          (2)
dynamics       q[n], qd[n], pi[ns]                    M[n x n], C[n x n], g[n]          (1)
lyapunov       q[n], qd[n], t[1], theta_hat[p],       V[1], Vdot[1]                     (58), (59)
               theta[p]
controller_    q[n], qd[n], t[1], theta_hat[p],       tau[n], theta_hat_dot[p]  (54), (55) with the
tunable        gains[3+n+p]                                                     gains as an input
controller_    q[n], qd[n], t[1], theta_hat[p],       tau[n], theta_hat_dot[p]  (54), (55) on measured
measured       x_meas[nx], visible[m] (, r_meas[nr])                            task variables
controller_    as controller_measured, then           tau[n], theta_hat_dot[p]  the measured law with
measured_      gains[3+n+p]                                                     the gains as an input
tunable                                                                         (generated only with
                                                                                codegen.gains: runtime)
diagnostics_   q, qd, t, theta_hat, theta, x_meas,    as diagnostics            (not generated)
measured       visible (, r_meas)
============== ===================================== =============================================

``controller_measured`` takes the measured x (and r, when r is an image: a camera gives it) instead of
the model's prediction from q, and a visibility flag per feature point (1.0 visible, 0.0 not):
where a feature point is not visible its x-feedback and weight are zero (so its x_d = x_c,
A = 0, xd_f = 0). ``J_x``, ``J_r`` and the motion of x and r in ``qdd_r`` come from the model.
With ``x_meas = x(q)``, ``visible = 1`` (and ``r_meas = r(q)``) it equals ``controller``. The
``x_meas`` entries of an invisible feature point are not read (they may be NaN): the controller
functions use ``x_c`` there, which gives the same value (``diagnostics_measured`` reports the
``x_meas`` it was given).

``Vdot`` is the right side of (59): ``-s' K_s s - k_p |alpha_x J_x' de_x + alpha_r J_r' de_r|^2``.
``r_active`` / ``x_active`` are 1.0 where the r- / x-feedback term is non-zero, else 0.0.
``det_B`` is ``det(I_n - J_x^+ A J_x)``, the matrix inverted in (53).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    import casadi

    from regfb_codegen.spec.types import Spec

__all__ = ["Model", "GENERATED_FUNCTIONS", "OPTIONAL_GENERATED_FUNCTIONS", "RUNTIME_GAINS_FUNCTIONS",
           "generated_names", "gains_mode"]

#: The functions written to C and Python by the code generator (required).
GENERATED_FUNCTIONS: tuple[str, ...] = ("controller", "diagnostics", "plant")
#: Generated as well when the model has them (every model built by regfb does).
OPTIONAL_GENERATED_FUNCTIONS: tuple[str, ...] = ("controller_tunable", "controller_measured")
#: Generated when the model has them and the spec asks for runtime gains (``codegen.gains``).
RUNTIME_GAINS_FUNCTIONS: tuple[str, ...] = ("controller_measured_tunable",)


def generated_names(functions: Mapping[str, object], gains: str = "constant") -> tuple[str, ...]:
    """Names of the functions to generate, in output order.

    Parameters
    ----------
    functions : Mapping
        The model's functions.
    gains : {"constant", "runtime"}
        The spec's ``codegen.gains``; with ``"runtime"`` the functions of
        :data:`RUNTIME_GAINS_FUNCTIONS` present in ``functions`` are generated too.

    Returns
    -------
    tuple of str
        The required functions and the optional ones present in ``functions``.
    """
    order = ("controller", "controller_tunable", "controller_measured",
             "controller_measured_tunable", "diagnostics", "plant")
    optional = OPTIONAL_GENERATED_FUNCTIONS + (RUNTIME_GAINS_FUNCTIONS if gains == "runtime" else ())
    present = set(GENERATED_FUNCTIONS) | {n for n in optional if n in functions}
    return tuple(n for n in order if n in present)


def gains_mode(model: object) -> str:
    """The spec's ``codegen.gains`` of ``model`` (``"constant"`` when it has none)."""
    spec = getattr(model, "spec", None)
    return str(getattr(getattr(spec, "codegen", None), "gains", "constant") or "constant")


@dataclass(frozen=True)
class Model:
    """A built regional feedback controller (immutable).

    Attributes
    ----------
    spec : Spec
        The spec it was built from.
    n, nx, nr, m : int
        Joints, dimension of x, dimension of r, feature points.
    theta_names : tuple of str
        Meaning of each entry of theta (base parameters), e.g. ``"I1 + m2*l1^2 + I2 + ..."``.
    pi_names : tuple of str
        Names of the standard inertial parameters (inputs ``pi`` of ``plant``/``dynamics``).
    base_matrix : tuple of tuple of float
        ``theta = base_matrix @ pi`` (p x ns): base parameters from standard ones.
    theta_hat0 : tuple of float
        Initial estimate theta_hat(0) (base parameters).
    pi_true : tuple of float
        Standard parameters of the simulated (true) plant.
    theta_true : tuple of float
        ``base_matrix @ pi_true``.
    functions : Mapping[str, casadi.Function]
        The named functions of the table above.
    gain_names, gains : tuple
        Names and spec values of the input ``gains`` of ``controller_tunable``:
        ``k_p, alpha_x, alpha_r, K_s[0..n-1], L_d[0..p-1]``.
    """

    spec: Spec
    n: int
    nx: int
    nr: int
    m: int
    theta_names: tuple[str, ...]
    pi_names: tuple[str, ...]
    base_matrix: tuple[tuple[float, ...], ...]
    theta_hat0: tuple[float, ...]
    pi_true: tuple[float, ...]
    theta_true: tuple[float, ...]
    functions: Mapping[str, casadi.Function] = field(repr=False)
    gain_names: tuple[str, ...] = ()
    gains: tuple[float, ...] = ()

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def p(self) -> int:
        return len(self.theta_names)

    def __getitem__(self, name: str) -> casadi.Function:
        return self.functions[name]
