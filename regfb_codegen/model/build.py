"""The regional feedback controller, Eqs. (1)-(59), assembled into a frozen :class:`Model`.

Stage 2 of the pipeline: :func:`build` takes a validated :class:`~regfb_codegen.spec.Spec` and
returns a :class:`~regfb_codegen.model.Model` of named CasADi SX functions, built by the steps of
:mod:`regfb_codegen.model.law` in order (each cites its equations; docs/theory.md links every
equation to its step). Quantities are built with respect to task-space symbols (``x``, ``x_d``,
``r``) first, wrapped in named functions, and then composed with the kinematics ``x(q)``,
``r(q)`` or with measurements. Where regfb departs from the paper (the guarded pseudo-inverse of
Remark 6, visibility, ``qdd_r`` by one directional derivative) the step says so.
"""

from __future__ import annotations

from regfb_codegen.model.law.desired import weight_and_desired
from regfb_codegen.model.law.diagnostics import diagnostics
from regfb_codegen.model.law.dynamics import robot_dynamics
from regfb_codegen.model.law.gains import adaptation_gain, controller_gains
from regfb_codegen.model.law.kinematics import kinematics
from regfb_codegen.model.law.lyapunov import lyapunov
from regfb_codegen.model.law.parameters import parameters
from regfb_codegen.model.law.potentials import potentials
from regfb_codegen.model.law.reference import reference_velocity
from regfb_codegen.model.law.symbols import make_symbols, task_sizes
from regfb_codegen.model.law.task import feature_blocks
from regfb_codegen.model.law.variants import controllers, substitution
from regfb_codegen.model.law.visibility import visibility
from regfb_codegen.model.linalg import small_inverse
from regfb_codegen.model.model import Model
from regfb_codegen.spec.types import Spec

__all__ = ["build", "small_inverse"]


def build(spec: Spec, *, dh_formulation: str | None = None) -> Model:
    """Build the symbolic model of a spec (Eqs. 1-59) and freeze it.

    Parameters
    ----------
    spec : Spec
        A validated spec (:func:`regfb_codegen.load_spec`).
    dh_formulation : str, optional
        Dynamics formulation of a DH robot (``rnea`` or ``jacobian``,
        :data:`regfb_codegen.symbolic.robot.DH_FORMULATIONS`); default the smaller one, ``rnea``.

    Returns
    -------
    Model
        The frozen model with the named functions listed in :mod:`regfb_codegen.model`.
    """
    gains = controller_gains(spec)                        # k_p, alpha_x, alpha_r, K_s of (54)
    sizes = task_sizes(spec)
    robot = robot_dynamics(spec, dh_formulation)          # (1)-(2), regressor, dynamics, plant
    sym = make_symbols(sizes, robot.p)
    kin = kinematics(spec, sym)                           # (3)-(6)
    blocks = feature_blocks(spec, sym)
    pot = potentials(spec, sym, blocks, gains)            # (28)-(46)
    des = weight_and_desired(spec, sym, blocks)           # (A.1)-(A.3), (48)-(52)
    vis = visibility(spec, sym, blocks, pot, des)         # deviation 4
    ref = reference_velocity(sym, kin, blocks, vis, robot)  # (53), Remark 6
    L_d = adaptation_gain(spec, robot.p)                  # L_d of (55)
    sub = substitution(spec, sym, kin, des, vis)
    ctl = controllers(sym, kin, vis, ref, robot, sub, gains, L_d)  # (53)-(55)
    lyap = lyapunov(sym, robot, vis, ctl.law, sub, gains, L_d)     # (58)-(59)
    diag = diagnostics(sym, kin, vis, ref, ctl.law, lyap, sub)
    functions = {
        f.name(): f
        for f in (ctl.controller, diag.diagnostics, robot.plant, kin.function, pot.potential_r,
                  pot.potential_x, des.weight, des.desired, ctl.qd_ref, ctl.qdd_ref,
                  robot.regressor, robot.dynamics, lyap.function, ctl.controller_tunable,
                  ctl.controller_measured, ctl.controller_measured_tunable,
                  diag.diagnostics_measured)
    }
    par = parameters(spec, robot)
    return Model(
        spec=spec,
        n=sizes.n,
        nx=sizes.nx,
        nr=sizes.nr,
        m=sizes.m,
        theta_names=robot.theta_names,
        pi_names=robot.pi_names,
        base_matrix=par.base_matrix,
        theta_hat0=par.theta_hat0,
        pi_true=par.pi_true,
        theta_true=par.theta_true,
        functions=functions,
        gain_names=ctl.gain_names,
        gains=ctl.gains,
    )
