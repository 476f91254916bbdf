"""The spec: a YAML file declaring robot, task variables, regions, potentials, trajectory, gains,
adaptation, simulation and code-generation options.

Stage 1 of the pipeline (validate -> build -> generate -> render): :func:`load_spec` reads and
validates a file and returns a frozen :class:`Spec`; nothing downstream reads YAML.

Numbers of the paper are kept as printed; numeric fields accept either numbers or constant
expressions such as ``pi/15`` (parsed by :mod:`regfb_codegen.core.expr`, never ``eval``).
The key reference is ``docs/spec.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Union

if TYPE_CHECKING:  # pragma: no cover
    from regfb_codegen.errors import SpecError

__all__ = [
    "LINT_CONDITIONS",
    "LintWaiver",
    "LintOptions",
    "Link",
    "DHLink",
    "Pose",
    "UrdfLink",
    "UrdfSource",
    "JointEffects",
    "Robot",
    "FeaturePoint",
    "Camera",
    "TaskVariable",
    "JointRegion",
    "SuperellipseRegion",
    "BoxRegion",
    "ExpressionRegion",
    "ReachingRegion",
    "MatchedRegion",
    "Weight",
    "DesiredExternal",
    "DesiredInternal",
    "TaskRegion",
    "Trajectory",
    "Feature",
    "Controller",
    "Adaptation",
    "PlantLink",
    "SensorRegion",
    "Sensor",
    "JointSensing",
    "Simulation",
    "Codegen",
    "Spec",
]

Vec = tuple[float, ...]


@dataclass(frozen=True)
class Link:
    """One link of a planar serial chain of revolute joints (model / nominal values).

    ``length`` [m] from joint i to joint i+1; ``mass`` [kg]; ``com`` [m] centre of mass in the
    link frame (x along the link); ``inertia`` [kg m^2] about the z axis through the centre of mass.
    """

    length: float
    mass: float
    com: tuple[float, float]
    inertia: float


@dataclass(frozen=True)
class DHLink:
    """One link of a spatial serial chain in standard Denavit-Hartenberg parameters.

    Frame i follows frame i-1 by ``Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)``; joint i
    moves about / along ``z_{i-1}``: ``theta = q_i + theta_offset`` (revolute) or
    ``d = q_i + d`` (prismatic, ``theta = theta_offset``). ``a``, ``d`` [m], ``alpha``,
    ``theta_offset`` [rad]; ``mass`` [kg]; ``com`` [m] centre of mass in link frame i;
    ``inertia`` [kg m^2] ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` about the centre of mass, axes of
    link frame i.
    """

    a: float
    alpha: float
    d: float
    theta_offset: float
    joint: Literal["revolute", "prismatic"]
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Pose:
    """A rigid transform: ``rotation`` (3x3, row-major, 9 numbers) and ``xyz`` [m], the pose of a
    child frame in its parent frame (``p_parent = R p_child + xyz``)."""

    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class UrdfLink:
    """One moving joint of a URDF chain and the link it moves (``robot.kind: urdf``;
    docs/spec.md).

    ``origin``: the pose of the joint frame (= link frame ``name``) in the previous moving link's
    frame (the ``base_link`` frame for the first), the fixed joints in between composed into it.
    The joint turns about (``revolute``, ``continuous``) or slides along (``prismatic``) the unit
    ``axis`` of that frame. ``mass`` [kg], ``com`` [m] (link frame) and ``inertia`` [kg m^2]
    ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` about the centre of mass, link-frame axes: those of the
    link and of every link rigidly attached to it by fixed joints, combined. ``lower`` /
    ``upper`` [rad or m] (``None`` for a continuous joint or without ``<limit>``), ``effort``
    [N m or N], ``velocity`` [rad/s or m/s], ``damping`` and ``friction`` (``<dynamics>``;
    ``None``: absent) are the URDF's; ``line`` is the joint's line in the URDF file.
    """

    name: str
    joint_name: str
    joint: Literal["revolute", "continuous", "prismatic"]
    origin: Pose
    axis: tuple[float, float, float]
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float | None = None
    friction: float | None = None
    line: int = 0


@dataclass(frozen=True)
class UrdfSource:
    """Where a URDF robot comes from: ``file`` as the spec writes it (relative to the spec's
    folder), the SHA-256 of its bytes (part of :attr:`Spec.sha256`), the chain's ``base_link``
    and ``tip_link``, ``tip``: the pose of the tip link's frame in the last moving link's frame
    (fixed joints composed), and ``tool`` [m]: the tool point in the tip link's frame (the origin
    of the frame that feature points of the last link are given in)."""

    file: str
    sha256: str
    base_link: str
    tip_link: str
    tip: Pose = Pose()
    tool: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class JointEffects:
    """Actuator and friction effects of one joint (docs/spec.md, ``robot.joints``;
    docs/theory.md, "Friction and armature"). Every field ``None``: the effect is absent.

    ``viscous`` [N m s/rad] ``F_v``, ``coulomb`` [N m] ``F_c``: the friction torque
    ``F_v qd + F_c sgn(qd)`` (for a prismatic joint N s/m and N). ``coulomb_smoothing`` [rad/s]
    ``v_s``: ``sgn(qd) = tanh(qd / v_s)``; ``None`` (only in the simulated plant) is the exact
    ``sign(qd)`` with ``sign(0) = 0``. ``armature`` [kg m^2] ``gear^2 J_rotor``, added to the
    diagonal of ``M(q)``. In ``robot.joints`` a given key (even ``0``) makes the effect part of
    the model: one regressor column and one adapted parameter (55) per effect and joint.
    """

    viscous: float | None = None
    coulomb: float | None = None
    coulomb_smoothing: float | None = None
    armature: float | None = None


@dataclass(frozen=True)
class Robot:
    """The robot: ``kind`` is ``"planar"`` (revolute joints about z, links in the x-y plane),
    ``"dh"`` (a spatial serial chain in standard Denavit-Hartenberg parameters) or ``"urdf"`` (a
    spatial serial chain read from a URDF file, ``urdf`` says which file and which chain).

    ``gravity`` has 2 components for ``planar`` (in the plane of motion) and 3 for ``dh`` (world
    frame; also ``urdf``). ``base`` (``dh``, ``urdf``) is the pose of frame 0 (``urdf``: of the
    ``base_link`` frame) in the world frame:
    ``(x, y, z, roll, pitch, yaw)``, rotation ``Rz(yaw) Ry(pitch) Rx(roll)``.

    ``torque_limits`` [N m] (optional, one per joint, each > 0): the actuators' limits. The
    firmware ``step`` clamps joint i's torque to ``[-torque_limits[i], torque_limits[i]]`` and
    reports it (``outputs.saturated``), and the simulation applies the same clamp to the plant;
    ``None`` (the default): no limit.

    ``joint_limits`` (optional, one entry per joint): ``(lower, upper)`` [rad, or m for a
    prismatic joint], the range the joint cannot leave, or ``None`` for a continuous revolute
    joint (it turns without end: every 2 pi turn is the same pose, and the regions on its angle
    are 2 pi-periodic, docs/theory.md "Periodic joints"). ``None`` for the whole field (the
    default): every revolute joint continuous and every prismatic joint without a declared range.
    :attr:`revolute` and :attr:`continuous` give the per-joint facts.
    """

    kind: Literal["planar", "dh", "urdf"]
    links: tuple[Link, ...] | tuple[DHLink, ...] | tuple[UrdfLink, ...]
    gravity: tuple[float, ...]  # [m/s^2]; (0, 0) for a horizontal SCARA
    base: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    torque_limits: tuple[float, ...] | None = None  # [N m], one per joint
    #: per-joint friction and armature of the model (``None``: a rigid, frictionless model)
    joints: tuple[JointEffects, ...] | None = None
    #: per joint ``(lower, upper)`` or ``None`` (continuous); ``None``: all revolute continuous
    joint_limits: tuple[tuple[float, float] | None, ...] | None = None
    #: the URDF file and chain of a ``urdf`` robot (``None`` for the other kinds)
    urdf: UrdfSource | None = None

    @property
    def spatial(self) -> bool:
        """Whether the chain is spatial (``dh``, ``urdf``: 3-D points, 10 parameters per link)."""
        return self.kind != "planar"

    @property
    def n(self) -> int:
        """The number of joints (one per link)."""
        return len(self.links)

    @property
    def revolute(self) -> tuple[bool, ...]:
        """Per joint: whether it is revolute (planar links all are; a DH or URDF link says)."""
        return tuple(getattr(lk, "joint", "revolute") != "prismatic" for lk in self.links)

    @property
    def continuous(self) -> tuple[bool, ...]:
        """Per joint: whether it is a continuous revolute joint (revolute, no declared range),
        whose angle the regions treat as periodic (docs/theory.md, "Periodic joints")."""
        lim = self.joint_limits or (None,) * self.n
        return tuple(rev and lim[j] is None for j, rev in enumerate(self.revolute))

    def joint_range(self, j: int) -> tuple[float, float] | None:
        """The declared ``(lower, upper)`` of joint ``j`` (0-based), ``None`` if it has none."""
        return None if self.joint_limits is None else self.joint_limits[j]

    @property
    def planar_links(self) -> tuple[Link, ...]:
        """``links`` of a ``planar`` robot, typed as such (``TypeError`` for a ``dh`` one)."""
        out = tuple(lk for lk in self.links if isinstance(lk, Link))
        if len(out) != len(self.links):
            raise TypeError(f"a {self.kind!r} robot has no planar links")
        return out

    @property
    def dh_links(self) -> tuple[DHLink, ...]:
        """``links`` of a ``dh`` robot, typed as such (``TypeError`` for a ``planar`` one)."""
        out = tuple(lk for lk in self.links if isinstance(lk, DHLink))
        if len(out) != len(self.links):
            raise TypeError(f"a {self.kind!r} robot has no Denavit-Hartenberg links")
        return out

    @property
    def urdf_links(self) -> tuple[UrdfLink, ...]:
        """``links`` of a ``urdf`` robot, typed as such (``TypeError`` for another kind)."""
        out = tuple(lk for lk in self.links if isinstance(lk, UrdfLink))
        if len(out) != len(self.links) or self.urdf is None:
            raise TypeError(f"a {self.kind!r} robot has no URDF links")
        return out


@dataclass(frozen=True)
class FeaturePoint:
    """A point fixed to link ``link`` (1-based): ``tool`` [m] in the frame of that link (the
    link's distal frame: for a planar chain the frame at the end of link ``link``, x along the
    link; for a DH chain DH frame ``link``; for a URDF chain the frame of the link moved by joint
    ``link``, and for the last link the tool frame: the tip link's axes at ``robot.tool``)."""

    link: int
    tool: tuple[float, ...]


@dataclass(frozen=True)
class Camera:
    """A camera model mapping a world point to image coordinates (Eq. 13).

    ``affine`` (a camera looking down on a planar robot, e.g. the PSD camera of Sec. 5.2):
    ``x = diag(scale) Rot(rotation) [p_x, p_y] + offset``, with ``scale`` in image units per metre
    (volts or pixels per metre; a negative entry flips an axis), ``rotation`` [rad] the angle of the
    image axes in the robot plane, ``offset`` in image units.

    ``pinhole``: the point in the camera frame ``p_c = R^T (p - position)``, with
    ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (``rpy``) the orientation of the camera frame in the world
    (optical axis = camera z) and ``position`` [m] its origin; image
    ``x = [f_x p_cx / p_cz + c_x, f_y p_cy / p_cz + c_y]`` with ``focal`` = (f_x, f_y) and
    ``principal`` = (c_x, c_y) in pixels. A planar robot's points lie in the plane z = 0.

    ``units`` names the image unit (``"V"``, ``"px"``); it is used in reports and plots.
    """

    model: Literal["affine", "pinhole"]
    scale: tuple[float, float] = (1.0, 1.0)
    rotation: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)
    focal: tuple[float, float] = (1.0, 1.0)
    principal: tuple[float, float] = (0.0, 0.0)
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    units: str = ""


@dataclass(frozen=True)
class TaskVariable:
    """A task variable, Eqs. (3)-(6), (13), (16)-(17).

    ``joint``: r = q (Eq. 6). ``cartesian``: the stacked positions of ``points`` (in the plane for
    a planar robot, 3-D world positions for a DH robot; Eq. 5). ``image``: the stacked images of
    ``points`` through ``camera`` (2 coordinates per point; Eq. 13). Each point is one feature
    point of Eqs. (20)-(27) when the variable is x.
    """

    kind: Literal["joint", "cartesian", "image"]
    points: tuple[FeaturePoint, ...] = ()
    camera: Camera | None = None

    @property
    def tool(self) -> tuple[float, ...]:
        """Tool offset of the first point (``(0, 0)`` for a joint variable)."""
        return self.points[0].tool if self.points else (0.0, 0.0)

    @property
    def units(self) -> str:
        """Unit of the variable: ``rad`` (joint), ``m`` (cartesian) or the camera's unit."""
        if self.kind == "joint":
            return "rad"
        if self.kind == "cartesian":
            return "m"
        return self.camera.units if self.camera is not None else ""


@dataclass(frozen=True)
class JointRegion:
    """Joint-space band of Eqs. (7)-(8) on joint ``joint`` (1-based).

    external: ``h = b^2 - (q_j - c)^2 >= 0``; internal: ``h = (q_j - c)^2 - b^2 <= 0``,
    with ``b = half_width`` [rad] and ``c = center`` [rad].
    """

    side: Literal["external", "internal"]
    k_r: float
    joint: int
    center: float
    half_width: float


@dataclass(frozen=True)
class SuperellipseRegion:
    """Superellipse in r: external ``h = 1 - sum(((r-c)/a)^n) >= 0``, internal ``h = -(...) <= 0``."""

    side: Literal["external", "internal"]
    k_r: float
    center: Vec
    semi_axes: Vec
    order: int


@dataclass(frozen=True)
class BoxRegion:
    """Per-axis box of Eq. (15), external only, vector valued (one component per axis k):

    ``h_k = (r_k - c_k)^2 / (b_k - c_k)^2 - 1 >= 0`` with ``b_k = lower_k`` where ``r_k <= c_k``
    and ``upper_k`` otherwise (``lower`` and ``upper`` are absolute boundary positions).
    """

    side: Literal["external"]
    k_r: float
    center: Vec
    lower: Vec
    upper: Vec


@dataclass(frozen=True)
class ExpressionRegion:
    """A region function ``h(r)`` given as an expression of ``r1..r_nr`` (and ``q1..qn`` when r = q).

    Sign convention of the paper: external regions use r-feedback where ``h >= 0`` (Eq. 18),
    internal regions where ``h <= 0`` (Eq. 19).
    """

    side: Literal["external", "internal"]
    k_r: float
    expression: str


#: A reaching region in r (``regions.reaching``), where r-feedback acts: Eqs. (7)-(19).
ReachingRegion = Union[JointRegion, SuperellipseRegion, BoxRegion, ExpressionRegion]  # noqa: UP007


@dataclass(frozen=True)
class MatchedRegion:
    """How a ``kind: matched`` r-region was derived from an x-region (Remark 2); see
    :mod:`regfb_codegen.symbolic.matching`. The region itself is an ordinary entry of ``Spec.reaching``.

    ``key``: key path of the entry (``regions.reaching.internal[0]``); ``source``: key path of
    the x-region (``regions.desired.internal[0]``); ``level``: ``"region"`` (matched to
    ``f = 0``) or ``"reference"`` (the reference region, Eqs. 34, 37); ``margin``: the margin
    used, per axis of r in units of r (one entry, rad, for a joint band); ``absolute``: whether
    the spec gave it in units of r (else relative to ``absent_extent``, the half-extent per axis
    of the image in r of the source's boundary, or the half-width of the joint band where the
    x-feedback is absent); ``nominal_map``, ``result``: one-line descriptions.
    """

    key: str
    source: str
    level: str
    margin: Vec
    absolute: bool
    absent_extent: Vec
    nominal_map: str
    result: str


@dataclass(frozen=True)
class Weight:
    """Weight-factor region of Appendix A: semi-axes ``c`` (external) or ``d`` (internal), and
    ``kappa`` (kappa_w < 1). Centre and order are those of the region it belongs to."""

    semi_axes: Vec
    kappa: float
    #: accept a weight region that reaches beyond the reference region, against Eq. (47):
    #: the proof's V-dot <= 0 (59) then does not cover the part of the band outside it.
    beyond_reference_region: bool = False


@dataclass(frozen=True)
class DesiredExternal:
    """External x-region, Eqs. (22), (34), (35): x-feedback feasible where ``f_E <= 0``."""

    center: Vec
    semi_axes: Vec  # a_ik
    order: int  # n_Ei (even)
    kappa: float  # 0 < kappa_E < 1
    k_x: float  # k_xEi
    weight: Weight  # c_ik, kappa_wi


@dataclass(frozen=True)
class DesiredInternal:
    """Internal x-region, Eqs. (23), (37), (38): x-feedback infeasible where ``f_I < 0``."""

    center: Vec
    semi_axes: Vec  # b_ijk
    order: int  # n_Iij (even)
    kappa: float  # kappa_I > 1
    k_x: float  # k_xIij
    k_c: float  # k_cij of Eq. (40)
    weight: Weight  # d_ijk, kappa_wij


@dataclass(frozen=True)
class TaskRegion:
    """Task-oriented region of Eqs. (26)-(27), (39): absolute boundary positions per axis and side
    (``lower`` used where ``x_k <= x_dk``, ``upper`` otherwise) and gain ``k_T``.

    ``boundary`` selects how the side is chosen: ``"per_side"`` is the paper's switch of (27);
    ``"smooth"`` blends the two sides' boundary distances over ``|x_k - x_dk| < width`` (a
    documented deviation, docs/theory.md "Smooth task boundary"; ``width`` is 0 for per_side)."""

    lower: Vec
    upper: Vec
    k_T: float
    boundary: str = "per_side"
    width: float = 0.0


@dataclass(frozen=True)
class Trajectory:
    """Desired trajectory, Eqs. (48)-(49): ``x_d = x_c + w(x) x_v(t)``.

    ``varying`` holds one expression of ``t`` per axis; ``period`` [s] is its period: the loader
    checks ``x_v(t + period) = x_v(t)``, and with several feature points every point's ``x_v``
    repeats with the period of point 0. The metrics use it (the "last period" of a run) and the
    firmware evaluates the law at ``t`` modulo it (``<prefix>_fw.h``)."""

    constant: Vec
    varying: tuple[str, ...]
    period: float


@dataclass(frozen=True)
class Feature:
    """Everything of one feature point i: its x-regions, task region and trajectory."""

    external: DesiredExternal
    internal: tuple[DesiredInternal, ...]
    task: TaskRegion
    trajectory: Trajectory


@dataclass(frozen=True)
class Controller:
    """Gains of the control law (53)-(54)."""

    k_p: float
    alpha_x: float
    alpha_r: float
    K_s: Vec  # diagonal of K_s


@dataclass(frozen=True)
class Adaptation:
    """Adaptation law (55): diagonal of ``L_d`` (one entry per base parameter, or one entry used
    for all) and the initial estimate ``theta0`` (``None`` = the nominal parameters of ``robot``)."""

    L_d: Vec
    theta0: Vec | None


@dataclass(frozen=True)
class PlantLink:
    """True inertial parameters of one link of the simulated plant (units as in :class:`Link`;
    for a DH robot as in :class:`DHLink`: ``com`` 3 numbers, ``inertia`` 6 numbers)."""

    mass: float
    com: tuple[float, ...]
    inertia: float | tuple[float, ...]


@dataclass(frozen=True)
class SensorRegion:
    """A superellipse in sensor (image) coordinates: ``sum_k ((x_k - c_k) / a_k)^n - 1``."""

    center: Vec
    semi_axes: Vec
    order: int


@dataclass(frozen=True)
class Sensor:
    """The simulated sensor of a task variable (measured task variables, docs/theory.md).

    ``camera``: the true camera (``None``: the model's own camera, or the exact kinematics for a
    cartesian variable). A feature point is visible where its true image lies in the
    ``field_of_view`` (``None``: the feature's own external x-region ``f_E <= 0``) and outside
    every ``occlusions`` region (``None``: the feature's internal x-regions, invisible where
    ``f_I < 0``); ``visibility: false`` makes every point always visible. ``noise``: standard
    deviation of white Gaussian noise added to each coordinate (units of the variable),
    drawn from a generator seeded with ``seed``.
    """

    camera: Camera | None = None
    field_of_view: SensorRegion | None = None
    occlusions: tuple[SensorRegion, ...] | None = None
    visibility: bool = True
    noise: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class JointSensing:
    """The joint sensing of the sampled simulation (``simulation.sensing``; docs/spec.md).

    At sample k the controller reads ``q_m = Delta round((q_k + w_k) / Delta)`` with
    ``Delta = 2 pi / encoder_counts`` [rad] (``None``: no quantisation) and ``w_k`` white
    Gaussian noise of standard deviation ``noise_std`` [rad] (seeded with ``seed``); with an
    encoder, noise or ``velocity_filter_hz`` its ``qd`` is the backward difference of ``q_m``
    through a first-order low-pass of cut-off ``velocity_filter_hz`` [Hz] (``None``: the raw
    difference), else the true ``qd``; and both reach it ``delay_samples`` samples late. One entry
    per joint in ``encoder_counts`` and ``noise_std``.
    """

    encoder_counts: tuple[int, ...] | None = None
    velocity_filter_hz: float | None = None
    delay_samples: int = 0
    noise_std: tuple[float, ...] | None = None
    seed: int = 0

    @property
    def active(self) -> bool:
        """Whether any effect is on (``False``: the controller reads the true state)."""
        return (self.encoder_counts is not None or self.velocity_filter_hz is not None
                or self.delay_samples > 0
                or (self.noise_std is not None and any(v > 0 for v in self.noise_std)))


@dataclass(frozen=True)
class Simulation:
    """Simulation set-up: true plant, initial state, duration, control rate and tolerances.

    ``sensor_x`` / ``sensor_r``: sensor models of x and r (``None``: the controller uses the
    model's prediction from q, as without sensors). ``plant_joints``: the plant's joint effects
    (``simulation.plant.joints``)."""

    plant: tuple[PlantLink, ...]
    q0: Vec
    qd0: Vec
    duration: float
    rate_hz: float
    rtol: float = 1e-9
    atol: float = 1e-11
    mode: Literal["continuous", "sampled"] = "sampled"
    backend: Literal["symbolic", "python", "c"] = "c"
    #: the plant: regfb's own (``plant`` function) or MuJoCo's (regfb_codegen.run.mujoco_engine)
    engine: Literal["regfb", "mujoco"] = "regfb"
    #: upper bounds on simulation metrics, e.g. (("tracking_error_max_last_period", 1e-3),)
    checks: tuple[tuple[str, float], ...] = ()
    sensor_x: Sensor | None = None
    sensor_r: Sensor | None = None
    #: per-joint friction and armature of the simulated plant (``None``: rigid, frictionless);
    #: default the model's ``robot.joints`` with the exact ``sign(qd)`` for Coulomb friction
    plant_joints: tuple[JointEffects, ...] | None = None
    #: encoder quantisation, velocity estimate, delay and noise of the sampled loop
    #: (``None``: the controller reads the true state)
    sensing: JointSensing | None = None


@dataclass(frozen=True)
class Codegen:
    """Code-generation options.

    ``prefix`` of every C symbol (``<prefix>_controller`` ...); ``real``: the default precision of
    the generated C (both compile from the same source, see the header); ``integrator`` of
    theta_hat in the firmware ``step`` (explicit Euler or trapezoidal); ``gains``: the controller
    gains baked in as constants or tunable at run time through the params struct.
    """

    prefix: str
    real: Literal["double", "float"] = "double"
    integrator: Literal["euler", "trapezoidal"] = "euler"
    gains: Literal["constant", "runtime"] = "constant"


@dataclass(frozen=True)
class LintWaiver:
    """One accepted lint finding (``lint.accept``, docs/spec.md): the finding's ``condition``
    (one of :data:`LINT_CONDITIONS`), ``where`` (a glob pattern matched against the finding's
    place label, ``*`` for every finding of the condition) and the ``reason`` it is inherent
    (printable one-line text; printed by ``regfb lint``, never written to a generated file).
    """

    condition: str
    where: str
    reason: str


@dataclass(frozen=True)
class LintOptions:
    """The spec's ``lint`` section: the findings accepted as inherent (``accept``)."""

    accept: tuple[LintWaiver, ...] = ()


#: The condition names of ``regfb lint`` findings (:mod:`regfb_codegen.checks.lint`).
LINT_CONDITIONS = (
    "coverage",
    "overlap",
    "conditioning_x",
    "conditioning_r",
    "task_region",
    "weight_region",
    "det_B",
    "equilibrium",
    "plateau",
    "task_inside_external",
    "camera_depth",
    "periodicity",
    "sampled_loop",
)


@dataclass(frozen=True)
class Spec:
    """A validated spec. Frozen: pass it from stage to stage.

    ``lines`` maps key paths (``regions.desired.external[0].kappa``) to 1-based lines of ``file``,
    so later stages can report errors at the right place; ``sha256`` hashes the file's bytes
    (and, for a ``urdf`` robot, the URDF's: :func:`regfb_codegen.load.loader.load_spec`).
    """

    name: str
    description: str
    robot: Robot
    r: TaskVariable
    x: TaskVariable
    reaching: tuple[ReachingRegion, ...]
    features: tuple[Feature, ...]
    N: int
    controller: Controller
    adaptation: Adaptation
    simulation: Simulation
    codegen: Codegen
    #: the r-regions derived with ``kind: matched`` (in the order of their keys)
    matched: tuple[MatchedRegion, ...] = ()
    #: the ``lint`` section (findings accepted as inherent)
    lint: LintOptions = field(default_factory=LintOptions)
    file: str = ""
    sha256: str = ""
    lines: dict[str, int] = field(default_factory=dict, compare=False, hash=False)

    def line_of(self, key: str) -> int | None:
        """Line of key path ``key`` (or of its nearest enclosing key) in the spec file."""
        return nearest_line(self.lines, key)

    def error(self, key: str, message: str) -> SpecError:
        """A :class:`SpecError` located at ``key`` of this spec (for checks done after loading)."""
        from regfb_codegen.errors import SpecError

        return SpecError(message, file=self.file or None, line=self.line_of(key), key=key)


def nearest_line(lines: dict[str, int], key: str) -> int | None:
    """Line of key path ``key`` in ``lines``, or of its nearest enclosing key path
    (``a.b[2].c`` -> ``a.b[2]`` -> ``a.b`` -> ``a``); ``None`` if none is recorded."""
    k = key
    while k:
        if k in lines:
            return lines[k]
        cut = max(k.rfind("."), k.rfind("["))
        k = k[:cut] if cut > 0 else ""
    return None
