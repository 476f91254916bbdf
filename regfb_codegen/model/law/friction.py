"""Joint friction and armature: the extension of Eqs. (1)-(2) to a plant with actuators.

The rigid-body dynamics (1) gain, per joint i, a viscous torque ``F_v,i qd_i``, a Coulomb torque
``F_c,i sgn(qd_i)`` and the armature ``a_i = gear_i^2 J_rotor,i`` on the diagonal of ``M(q)``:

    ``(M(q) + diag(a)) qdd + C(q, qd) qd + g(q) + F_v qd + F_c sgn(qd) = tau``.

All three are linear in their parameters, so the regressor (2) gains one column per effect and
joint that the model declares (``robot.joints``): ``qdd_r,i e_i`` (armature), ``qd_r,i e_i``
(viscous) and ``tanh(qd_r,i / v_s,i) e_i`` (Coulomb, smooth with the declared velocity scale
``v_s,i``), and Eq. (55) adapts them like the inertial parameters. The friction columns are
evaluated on ``qd_r``, not on ``qd``: the mismatch against the plant's friction on ``qd`` is then
a function of ``s = qd - qd_r`` that the Lyapunov function (58) absorbs,

    ``Vdot = -s^T K_s s - k_p |v|^2 - s^T F_v s - sum_i F_c,i s_i (sgn_p(qd_i) - sgn_m(qd_r,i))``,

where ``sgn_p`` is the plant's sign and ``sgn_m`` the model's. Both viscous and Coulomb terms are
``<= 0`` whenever ``sgn_p = sgn_m`` is non-decreasing (``(a - b)(f(a) - f(b)) >= 0`` for a
monotone ``f``): exact for a plant with the model's smooth ``tanh`` form; for the exact
``sign`` in the plant the Coulomb term is bounded by ``F_c,i |s_i| (1 - tanh(|qd_i| / v_s,i))``
(docs/theory.md, "Friction and armature"). The simulated plant may carry effects the model does
not declare (unmodelled friction): their entries of ``pi`` have zero regressor columns.

The standard parameter vector ``pi`` of a spec with joint effects is the links' followed by one
entry per declared (effect, joint), effect-major: ``armature1..n``, ``viscous1..n``,
``coulomb1..n`` (only the declared ones, in the model or the plant).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from regfb_codegen.spec.types import JointEffects, Spec

__all__ = ["EFFECTS", "JointSlot", "JointModel", "joint_model", "JointTerms", "joint_terms",
           "smooth_sign"]

#: The joint effects, in the order of their entries of ``pi``.
EFFECTS = ("armature", "viscous", "coulomb")


@dataclass(frozen=True)
class JointSlot:
    """One (effect, joint) entry of ``pi``: ``joint`` 0-based; ``modelled`` when the model
    declares it (a regressor column); ``model_smoothing`` / ``plant_smoothing`` the ``v_s`` of a
    Coulomb entry (``None`` in the plant: the exact ``sign``)."""

    effect: str
    joint: int
    modelled: bool
    nominal: float
    true: float
    model_smoothing: float | None = None
    plant_smoothing: float | None = None

    @property
    def name(self) -> str:
        """Its name in ``pi_names`` (``viscous2``: joint 2, 1-based)."""
        return f"{self.effect}{self.joint + 1}"


@dataclass(frozen=True)
class JointModel:
    """The declared joint effects of a spec, in the order of their entries of ``pi``."""

    slots: tuple[JointSlot, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the entries of ``pi``."""
        return tuple(sl.name for sl in self.slots)

    @property
    def nominal(self) -> tuple[float, ...]:
        """The model's values (``robot.joints``; 0 where only the plant has the effect)."""
        return tuple(sl.nominal for sl in self.slots)

    @property
    def true(self) -> tuple[float, ...]:
        """The plant's values (``simulation.plant.joints``; 0 where only the model has it)."""
        return tuple(sl.true for sl in self.slots)


def _value(joints: tuple[JointEffects, ...] | None, i: int, effect: str) -> float | None:
    return None if joints is None else getattr(joints[i], effect)


def joint_model(spec: Spec) -> JointModel | None:
    """The (effect, joint) entries a spec declares in ``robot.joints`` or the plant's joints.

    Parameters
    ----------
    spec : Spec
        A validated spec.

    Returns
    -------
    JointModel or None
        ``None`` when neither the model nor the plant declares any effect: the rigid,
        frictionless robot of the paper, built exactly as without the keys.
    """
    model, plant = spec.robot.joints, spec.simulation.plant_joints
    slots = []
    for effect in EFFECTS:
        for i in range(spec.robot.n):
            nom, tru = _value(model, i, effect), _value(plant, i, effect)
            if nom is None and tru is None:
                continue
            slots.append(JointSlot(
                effect=effect, joint=i, modelled=nom is not None,
                nominal=0.0 if nom is None else nom, true=0.0 if tru is None else tru,
                model_smoothing=_value(model, i, "coulomb_smoothing"),
                plant_smoothing=_value(plant, i, "coulomb_smoothing"),
            ))
    return JointModel(slots=tuple(slots)) if slots else None


@dataclass(frozen=True)
class JointTerms:
    """The joint effects as expressions of their entries ``pj`` of ``pi``.

    ``tau_model`` is the model's ``diag(a) qdd_r + F_v qd_r + F_c tanh(qd_r / v_s)`` (modelled
    entries only: the regressor's columns); ``armature`` the diagonal added to ``M`` (every
    entry: the plant's inertia); ``friction`` the plant's ``F_v qd + F_c sgn_p(qd)`` (every
    entry, the plant's sign).
    """

    pj: ca.SX
    tau_model: ca.SX
    armature: ca.SX
    friction: ca.SX


def smooth_sign(v: ca.SX, scale: float) -> ca.SX:
    """``tanh(v / scale)``: the model's sign, odd, strictly increasing, ``|.| < 1``."""
    return ca.tanh(v / scale)


def joint_terms(jm: JointModel, n: int, qd: ca.SX, qd_r: ca.SX, qdd_r: ca.SX) -> JointTerms:
    """The joint effects of :class:`JointModel` ``jm`` as CasADi expressions.

    Parameters
    ----------
    jm : JointModel
        The declared entries.
    n : int
        The number of joints.
    qd, qd_r, qdd_r : casadi.SX
        The joint velocity (the plant's friction) and the reference velocity and acceleration
        (the regressor's columns).

    Returns
    -------
    JointTerms
        ``pj`` and the three expressions, linear in ``pj``.
    """
    pj = ca.SX.sym("pj", len(jm.slots))
    tau_model = ca.SX.zeros(n)
    armature = ca.SX.zeros(n)
    friction = ca.SX.zeros(n)
    for k, sl in enumerate(jm.slots):
        i, p = sl.joint, pj[k]
        if sl.effect == "armature":
            armature[i] += p
            model_col = qdd_r[i]
            plant_term = None
        elif sl.effect == "viscous":
            model_col = qd_r[i]
            plant_term = qd[i]
        else:
            assert sl.model_smoothing is not None or not sl.modelled
            model_col = (smooth_sign(qd_r[i], sl.model_smoothing)
                         if sl.model_smoothing is not None else ca.SX(0))
            # the exact sign with sign(0) = 0 (no static friction at rest; docs/theory.md)
            plant_term = (ca.sign(qd[i]) if sl.plant_smoothing is None
                          else smooth_sign(qd[i], sl.plant_smoothing))
        if sl.modelled:
            tau_model[i] += p * model_col
        if plant_term is not None:
            friction[i] += p * plant_term
    return JointTerms(pj=pj, tau_model=tau_model, armature=armature, friction=friction)
