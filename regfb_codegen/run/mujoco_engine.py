"""MuJoCo as the closed loop's plant: the generated C controller drives an engine regfb did not
write.

:func:`simulate_mujoco` runs the sampled loop of :func:`regfb_codegen.run.simulation.simulate`
(``mode: sampled``) with MuJoCo in place of regfb's plant: at ``t_k = k T``, ``T = 1 /
rate_hz``, the controller under test (the generated C library, :func:`load_backend` ``"c"``)
reads MuJoCo's ``(q_k, qd_k)`` and returns ``tau_k`` (Eq. 54) and ``dtheta_hat/dt`` (Eq. 55);
``tau_k`` (clamped to ``robot.torque_limits``) is held on ``[t_k, t_k + T)`` as the motors'
``ctrl`` while MuJoCo takes ``substeps`` steps of ``T / substeps``; ``theta_hat`` advances by
explicit Euler. The model is :func:`regfb_codegen.emit.mjcf.spec_to_mjcf` of the spec: the true
plant's parameters, gravity, joint axes. The result is a
:class:`~regfb_codegen.run.simulation.SimulationResult` with the same diagnostics (evaluated
after the run at ``theta = model.theta_true``) and :func:`compute_metrics`, plus ``engine``,
``integrator``, ``timestep`` and ``mujoco_version`` in ``metrics``.

With MuJoCo's RK4 at the step of regfb's RK4 sub-steps both integrate the same ODE with the
same scheme, so the two runs differ only by rounding (MuJoCo's composite-rigid-body ``M``, RNE
bias and sparse ``L D L'`` solve against regfb's generated plant): README "MuJoCo" gives the
measured figures.

With sensor models (``simulation.sensors``, :mod:`regfb_codegen.run.sensors`) the controller
under test is ``controller_measured``, fed at every sample with the true sensors' reading of
MuJoCo's state, as in regfb's sampled loop; the diagnostics are then those of the measured law,
``x`` the true noise-free reading, plus ``x_meas``, ``visible`` (and ``r_meas``). With
``simulation.sensing`` the controller reads MuJoCo's joints through the same encoder model
(:mod:`regfb_codegen.run.sensing`) and ``q_meas``, ``qd_meas`` are added. With joint friction
in the plant (MJCF ``damping``, ``frictionloss``) the friction torque MuJoCo applies at each
sample is added as ``friction``, ``friction_viscous`` (``qfrc_damper``) and ``friction_coulomb``
(the ``frictionloss`` constraint's force), the keys of regfb's plant
(:func:`regfb_codegen.run.diagnostics.plant_friction`); the armature is inertia, not friction.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from regfb_codegen.emit.mjcf import DEFAULT_SUBSTEPS, INTEGRATORS, spec_to_mjcf
from regfb_codegen.run.actuators import saturated_samples, torque_limits
from regfb_codegen.run.backends import load_backend
from regfb_codegen.run.diagnostics import FRICTION_KEYS, sampled_diagnostics
from regfb_codegen.run.results import SimulationResult, run_metrics
from regfb_codegen.run.sensing import JointEncoders, joint_encoders
from regfb_codegen.run.sensors import SensorModel, sensor_model

__all__ = ["ENGINE", "friction_torque", "mujoco_model", "simulate_mujoco"]

#: The engine name recorded in ``metrics["engine"]``.
ENGINE = "mujoco"


def mujoco_model(model: Any, *, timestep: float, integrator: str = "RK4") -> Any:
    """The compiled MuJoCo model (``mujoco.MjModel``) of ``model.spec`` with the true plant.

    Parameters
    ----------
    model : Model
        A built model (:func:`regfb_codegen.build`).
    timestep : float
        MuJoCo's step [s].
    integrator : {"RK4", "implicit", "implicitfast", "Euler"}, optional
        MuJoCo's integrator (see :func:`regfb_codegen.emit.mjcf.spec_to_mjcf`).

    Returns
    -------
    mujoco.MjModel
        The model; ``ImportError`` when MuJoCo is not installed (``pip install 'regfb[mujoco]'``).
    """
    import mujoco

    return mujoco.MjModel.from_xml_string(
        spec_to_mjcf(model.spec, timestep=timestep, integrator=integrator))


def simulate_mujoco(model: Any, *, duration: float | None = None, substeps: int = DEFAULT_SUBSTEPS,
                    integrator: str = "RK4", rate_hz: float | None = None,
                    generated_dir: str | None = None, q0: Any = None,
                    backend: Any = None, record_friction: bool = True) -> SimulationResult:
    """Run the generated controller in closed loop with MuJoCo as the plant (sampled mode).

    Parameters
    ----------
    model : Model
        The built model; ``spec.simulation`` gives ``q0``, ``qd0``, duration and rate;
        ``theta_hat(0) = model.theta_hat0``.
    duration : float, optional
        Simulated time [s]; default ``spec.simulation.duration``.
    substeps : int, optional
        MuJoCo steps per control period (time step ``T / substeps``); 4, as regfb's sampled
        simulation.
    integrator : {"RK4", "implicit", "implicitfast", "Euler"}, optional
        MuJoCo's integrator.
    rate_hz : float, optional
        Control rate; default ``spec.simulation.rate_hz``.
    generated_dir : str, optional
        Folder of the generated code (only reported stale or not: the C is built from a fresh
        render, :func:`regfb_codegen.run.backends.load_backend`).
    q0 : array_like, optional
        Initial joint positions; default ``spec.simulation.q0``.
    backend : object, optional
        The controller under test (anything with ``controller(q, qd, t, theta_hat) -> (tau,
        theta_hat_dot)``, and ``controller_measured`` with sensor models); default the
        generated C library.
    record_friction : bool, optional
        Record MuJoCo's friction torque at every sample (an ``mj_forward`` a sample, which
        leaves the run as it is); ``False`` skips it (``regfb tune``'s trials, which need the
        tracking error only).

    Returns
    -------
    SimulationResult
        ``mode = "sampled"``, the time series on ``t_k = k / rate_hz`` and the metrics of
        :func:`compute_metrics` with ``engine``, ``integrator``, ``timestep``, ``substeps``,
        ``mujoco_version``, ``steps`` (controller calls), ``success``, ``message``,
        ``diverged``, ``wall_time_s`` (and ``torque_saturated_samples`` with
        ``robot.torque_limits``).

    Raises
    ------
    ValueError
        A non-positive duration, rate or ``substeps``, an unknown integrator or a ``q0`` of
        the wrong size.
    """
    import mujoco

    spec = model.spec
    sim = spec.simulation
    duration = float(sim.duration if duration is None else duration)
    rate = float(sim.rate_hz if rate_hz is None else rate_hz)
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError(f"duration must be positive, got {duration}")
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"rate_hz must be positive, got {rate}")
    if int(substeps) < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    period = 1.0 / rate
    h = period / int(substeps)
    n = int(model.n)
    q0 = np.asarray(sim.q0 if q0 is None else q0, dtype=float).reshape(-1)
    qd0 = np.asarray(sim.qd0, dtype=float).reshape(-1)
    th0 = np.asarray(model.theta_hat0, dtype=float)
    if q0.size != n or qd0.size != n:
        raise ValueError(f"initial state sizes q0={q0.size}, qd0={qd0.size} do not match the "
                         f"model (n={n})")
    ctrl = load_backend(model, "c", generated_dir) if backend is None else backend
    mj = mujoco_model(model, timestep=h, integrator=integrator)
    data = mujoco.MjData(mj)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(mj, data)
    tgrid = np.arange(int(round(duration * rate)) + 1) / rate
    sensor = sensor_model(model)  # a fresh one: its noise generators start from their seeds
    wall0 = time.perf_counter()
    friction = record_friction and bool(np.any(mj.dof_damping != 0)
                                        or np.any(mj.dof_frictionloss != 0))
    run = _loop(mujoco, mj, data, ctrl, tgrid, th0, period, int(substeps), torque_limits(model),
                sensor, joint_encoders(model, period), friction)
    wall = time.perf_counter() - wall0
    tt, Q, QD, TH, TAU, THD, calls, ok, msg, meas = run
    diag = sampled_diagnostics(model, tt, Q, QD, TH, meas, sensor)
    if meas is not None and "q_meas" in meas:  # simulation.sensing: the joint readings
        diag.update(q_meas=meas["q_meas"], qd_meas=meas["qd_meas"])
    if meas is not None and "friction" in meas:  # MuJoCo's friction torque at the samples
        diag.update({k: meas[k] for k in FRICTION_KEYS})
    metrics, outcome = run_metrics(
        tt, {"q": Q, "qd": QD, "theta_hat": TH, "tau": TAU, "theta_hat_dot": THD}, diag, ok, msg,
        period=float(spec.features[0].trajectory.period))
    metrics.update(engine=ENGINE, backend=str(getattr(ctrl, "kind", type(ctrl).__name__)),
                   mode="sampled", steps=int(calls), duration=float(tt[-1]) if tt.size else 0.0,
                   duration_requested=duration, rate_hz=rate, wall_time_s=wall, **outcome,
                   substeps=int(substeps), integrator=integrator, timestep=h,
                   mujoco_version=str(mujoco.__version__))
    metrics.update(saturated_samples(model, TAU))  # as regfb's simulate
    return SimulationResult(t=tt, q=Q, qd=QD, theta_hat=TH, tau=TAU, theta_hat_dot=THD,
                            diagnostics=diag, metrics=metrics, backend=metrics["backend"],
                            mode="sampled", spec_name=str(spec.name))


def friction_torque(mujoco: Any, mj: Any, data: Any) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's joint friction at the state of ``data`` after ``mj_forward``: the damping
    ``qfrc_damper`` (``-damping qd``) and the force of the ``frictionloss`` constraints
    (``efc_force`` of the rows of type ``mjCNSTR_FRICTION_DOF``, summed per dof; a soft
    constraint, ``|force| <= frictionloss``). One entry per dof [N m]."""
    coulomb = np.zeros(mj.nv)
    rows = np.flatnonzero(data.efc_type[:data.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
    if rows.size:
        np.add.at(coulomb, data.efc_id[rows], data.efc_force[rows])
    return data.qfrc_damper.copy(), coulomb


def _loop(mujoco: Any, mj: Any, data: Any, ctrl: Any, tgrid: np.ndarray, th0: np.ndarray,
          period: float, substeps: int, limits: np.ndarray | None,
          sensor: SensorModel | None, encoders: JointEncoders | None = None,
          friction: bool = False) -> tuple:
    """The zero-order-hold loop; stops at the first non-finite controller output or state.
    With a sensor model the measured law is called on the sensors' reading of the state; with
    ``simulation.sensing`` the controller reads the joint encoders
    (:mod:`~regfb_codegen.run.sensing`). With ``friction`` MuJoCo's friction torque at each
    sample (:func:`friction_torque`, with the sample's torque applied) is recorded: an
    ``mj_forward`` before the step, which leaves the run as it is (it does not touch the
    integration state; tested bit for bit)."""
    N, n, p = tgrid.size, mj.nq, th0.size
    Q, QD, TH = np.empty((N, n)), np.empty((N, n)), np.empty((N, p))
    TAU, THD = np.empty((N, n)), np.empty((N, p))
    FV, FC = np.zeros((N, n)), np.zeros((N, n))
    th = th0.copy()
    ok, msg, last, calls = True, "ok", N, 0
    log: list[tuple] = []
    joints: list[tuple[np.ndarray, np.ndarray]] = []
    for k in range(N):
        q, qd = data.qpos.copy(), data.qvel.copy()
        Q[k], QD[k], TH[k] = q, qd, th
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            ok, msg, last = False, f"non-finite MuJoCo state at t = {tgrid[k]:.6g} s", k
            break
        qc, qdc = (q, qd) if encoders is None else encoders.read(q, qd)
        joints.append((qc, qdc))
        if sensor is None:
            tau, thd = ctrl.controller(qc, qdc, tgrid[k], th)
        else:
            x, vis, r = sensor.measure(q)
            log.append((x, vis, r))
            args = ((qc, qdc, tgrid[k], th, x, vis) if r is None
                    else (qc, qdc, tgrid[k], th, x, vis, r))
            tau, thd = ctrl.controller_measured(*args)
        calls += 1
        TAU[k] = np.asarray(tau, dtype=float).reshape(-1)
        THD[k] = np.asarray(thd, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(TAU[k])) and np.all(np.isfinite(THD[k]))):
            ok, msg, last = False, f"non-finite controller output at t = {tgrid[k]:.6g} s", k
            break
        if limits is not None:
            TAU[k] = np.clip(TAU[k], -limits, limits)
        data.ctrl[:] = TAU[k]
        if friction:
            mujoco.mj_forward(mj, data)
            FV[k], FC[k] = friction_torque(mujoco, mj, data)
        if k + 1 < N:
            mujoco.mj_step(mj, data, substeps)
            th = th + period * THD[k]
    meas = None
    if sensor is not None:
        log = log[:last]
        meas = {"x_meas": np.array([m[0] for m in log]).reshape(len(log), -1),
                "visible": np.array([m[1] for m in log]).reshape(len(log), -1)}
        if log and log[0][2] is not None:
            meas["r_meas"] = np.array([m[2] for m in log])
    if encoders is not None:
        meas = {**(meas or {}), "q_meas": np.array([j[0] for j in joints[:last]]),
                "qd_meas": np.array([j[1] for j in joints[:last]])}
    if friction:
        meas = {**(meas or {}), "friction": FV[:last] + FC[:last],
                "friction_viscous": FV[:last], "friction_coulomb": FC[:last]}
    return (tgrid[:last], Q[:last], QD[:last], TH[:last], TAU[:last], THD[:last], calls, ok, msg,
            meas)
