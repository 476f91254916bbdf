"""Region matching (Remark 2, regfb_codegen.symbolic.matching): ``kind: matched`` r-regions.

Every containment is checked here through the *forward* map r -> x, written out by hand in this
file (the affine camera ``x = diag(s) Rot(theta) p + o``, the pinhole camera ``p_c = R^T (p - o)``,
``u = f X/Z + c``, the 2-link kinematics), independently of the fitting code and of
``regfb_codegen.symbolic.taskspace``:

- an internal matched region A must contain every r where the x-feedback of the internal
  x-region is absent (``f_I <= 0``) grown by the margin box M: no point ``a - delta`` with ``a``
  on the boundary of A and ``delta`` in M maps into ``f_I <= 0``;
- an external matched box B must keep its no-r-feedback interior inside ``f_E < 0`` shrunk by
  the margin: the whole box ``[lower - m, upper + m]`` maps into ``f_E < 0``;
- both fits are tight: they touch (the worst sample is within 1 % of the boundary level).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from regfb_codegen import build, load_spec
from regfb_codegen.core.expr import parse_expression
from regfb_codegen.errors import SpecError
from regfb_codegen.spec import BoxRegion, ExpressionRegion, JointRegion, SuperellipseRegion

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_5_1_singularity.yaml"

# ----------------------------------------------------------------------------- hand-written maps
CAM_A = {"scale": (25.0, -28.0), "rotation": 0.3, "offset": (10.7715, 0.5521)}  # V, robot plane
CAM_MICRO = {"scale": (4000.0, 4000.0), "rotation": 0.2, "offset": (2069.82, 64.13)}  # px
CAM_WIDE = {"focal": (800.0, 760.0), "principal": (320.0, 240.0), "position": (-0.42, 0.13, 1.2),
            "rpy": (math.pi - 0.15, 0.1, 0.2)}


def _rot(th: float) -> np.ndarray:
    return np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])


def affine(cam: dict, P: np.ndarray) -> np.ndarray:
    return P @ (np.diag(cam["scale"]) @ _rot(cam["rotation"])).T + np.array(cam["offset"])


def affine_inv(cam: dict, X: np.ndarray) -> np.ndarray:
    return (X - np.array(cam["offset"])) @ np.linalg.inv(np.diag(cam["scale"]) @ _rot(cam["rotation"])).T


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return Rz @ Ry @ Rx


def pinhole(cam: dict, P: np.ndarray) -> np.ndarray:
    R = _rpy(*cam["rpy"])
    P3 = np.hstack([P, np.zeros((P.shape[0], 1))])
    pc = (P3 - np.array(cam["position"])) @ R
    assert np.all(pc[:, 2] > 0)
    return np.stack([cam["focal"][0] * pc[:, 0] / pc[:, 2] + cam["principal"][0],
                     cam["focal"][1] * pc[:, 1] / pc[:, 2] + cam["principal"][1]], axis=1)


def pinhole_inv(cam: dict, U: np.ndarray) -> np.ndarray:
    R = _rpy(*cam["rpy"])
    d = np.stack([(U[:, 0] - cam["principal"][0]) / cam["focal"][0],
                  (U[:, 1] - cam["principal"][1]) / cam["focal"][1], np.ones(len(U))], axis=1) @ R.T
    o = np.array(cam["position"])
    lam = -o[2] / d[:, 2]
    assert np.all(lam > 0)
    return o[:2] + lam[:, None] * d[:, :2]


def f_se(X: np.ndarray, c, a, n: int) -> np.ndarray:  # Eqs. (22), (23)
    return np.sum(((X - np.asarray(c)) / np.asarray(a)) ** n, axis=1) - 1


def se_boundary(c, a, n: int, count: int = 4000) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, count, endpoint=False)
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    u /= (np.sum(np.abs(u) ** n, axis=1) ** (1 / n))[:, None]
    return np.asarray(c) + np.asarray(a) * u


def box_grid(lo, hi, k: int = 41) -> np.ndarray:
    g = [np.linspace(lo[i], hi[i], k) for i in range(2)]
    return np.stack([v.ravel() for v in np.meshgrid(*g)], axis=1)


def margin_grid(m, k: int = 5) -> np.ndarray:
    return box_grid(-np.asarray(m), np.asarray(m), k)


# ----------------------------------------------------------------------------- spec templates
LINKS = """robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}
"""
TAIL = """controller: {k_p: 1, alpha_x: 1, alpha_r: 1, K_s: [0.01, 0.01]}
adaptation: {L_d: [0.01]}
simulation: {q0: [1.19, 1.085], duration: 1, rate_hz: 1000}
"""
# the field of view and the occlusion of Sec. 5.2 (volts), and a microscope view in pixels
DESIRED_V = """  desired:
    external:
      - {center: [-0.22, 0.55], semi_axes: [1.85, 1.85], order: 10, kappa: 0.81, k_x: 0.01,
         weight: {semi_axes: [1.2, 1.2], kappa: 0.8}}
    internal:
      - {center: [-0.22, 1.75], semi_axes: [1.12, 0.2], order: 2, kappa: 1.25, k_x: 1.0,
         k_c: 0.05, weight: {semi_axes: [2.0, 0.36], kappa: 0.7}}
    task: {lower: [-1.72, -1.45], upper: [1.78, 2.25], k_T: 0.1}
trajectory: {constant: [-0.22, 0.55], varying: ["0.7*cos(0.4*t)", "0.7*sin(0.4*t)"],
             period: 2*pi/0.4}
"""
DESIRED_PX = """  desired:
    external:
      - {center: [320, 240], semi_axes: [300, 220], order: 10, kappa: 0.8, k_x: 0.01,
         weight: {semi_axes: [200, 150], kappa: 0.8}}
    internal:
      - {center: [320, 420], semi_axes: [150, 30], order: 2, kappa: 1.25, k_x: 1.0,
         k_c: 0.05, weight: {semi_axes: [280, 56], kappa: 0.7}}
    task: {lower: [0, 0], upper: [640, 480], k_T: 0.1}
trajectory: {constant: [320, 240], varying: ["100*cos(0.4*t)", "100*sin(0.4*t)"],
             period: 2*pi/0.4}
"""


def _cam_yaml(kind: str, cam: dict) -> str:
    if kind == "affine":
        return (f"{{model: affine, scale: {list(cam['scale'])}, rotation: {cam['rotation']}, "
                f"offset: {list(cam['offset'])}}}")
    return (f"{{model: pinhole, focal: {list(cam['focal'])}, principal: "
            f"{list(cam['principal'])}, position: {list(cam['position'])}, "
            f"rpy: {list(cam['rpy'])}}}")


def _write(tmp_path: Path, name: str, task: str, reaching: str, desired: str) -> Path:
    text = (f"name: {name}\n{LINKS}task:\n{task}potential: {{order: 4}}\nregions:\n"
            f"  reaching:\n{reaching}{desired}{TAIL}")
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def _spec_v(tmp_path: Path, reaching: str, name: str = "match_v"):
    task = (f"  r: {{kind: cartesian}}\n"
            f"  x: {{kind: image, camera: {_cam_yaml('affine', CAM_A)}}}\n")
    return load_spec(str(_write(tmp_path, name, task, reaching, DESIRED_V)))


def _spec_px(tmp_path: Path, reaching: str, name: str = "match_px"):
    task = (f"  r: {{kind: image, camera: {_cam_yaml('pinhole', CAM_WIDE)}}}\n"
            f"  x: {{kind: image, camera: {_cam_yaml('affine', CAM_MICRO)}}}\n")
    return load_spec(str(_write(tmp_path, name, task, reaching, DESIRED_PX)))


REACH_V = """    external:
      - kind: matched
        from: regions.desired.external[0]
        margin: 0.05
        k_r: 3.0e-7
    internal:
      - kind: matched
        from: regions.desired.internal[0]
        margin: 0.05
        k_r: 1.0e-4
"""


@pytest.fixture(scope="module")
def spec_v(tmp_path_factory):
    return _spec_v(tmp_path_factory.mktemp("m"), REACH_V)


# ----------------------------------------------------------------------------- checks by hand
def _check_internal(reg: SuperellipseRegion, psi, occl, m) -> float:
    """A contains {f_I <= 0} + M (through the forward map psi: r -> x); returns the smallest
    f_I met (0 < it: contained; small: tight)."""
    c_x, b, n_x = occl
    A = se_boundary(reg.center, reg.semi_axes, reg.order)
    D = margin_grid(m)
    P = (A[:, None, :] - D[None, :, :]).reshape(-1, 2)
    fI = f_se(psi(P), c_x, b, n_x)
    assert f_se(psi(np.array(reg.center)[None, :]), c_x, b, n_x)[0] < 0  # the occlusion is inside
    return float(fI.min())


def _check_box(reg: BoxRegion, psi, fov, m) -> tuple[float, float]:
    """[lower - m, upper + m] maps into f_E < 0; returns (max f_E on it, max f_E on the box
    enlarged by a further 0.2 % of its size, which must reach f_E >= 0: the box touches)."""
    c_x, a, n_x = fov
    lo, hi = np.array(reg.lower) - m, np.array(reg.upper) + m
    inside = float(f_se(psi(box_grid(lo, hi)), c_x, a, n_x).max())
    grow = 0.002 * (hi - lo)
    outside = float(f_se(psi(box_grid(lo - grow, hi + grow, 201)), c_x, a, n_x).max())
    return inside, outside


def _psi_v(R: np.ndarray) -> np.ndarray:  # r = p (robot plane) -> x = image (affine camera A)
    return affine(CAM_A, R)


def _psi_px(R: np.ndarray) -> np.ndarray:  # r = wide image -> x = microscope image
    return affine(CAM_MICRO, pinhole_inv(CAM_WIDE, R))


# ----------------------------------------------------------------------------- joint space, Sec. 5.1
def test_joint_bands_match_the_5_1_geometry(tmp_path):
    """r = q, x = tip of the 2-link arm: |x| = 2 l cos(q2/2). x-feedback of f_E (|p| <= 0.718 m)
    is absent for |q2| <= 2 acos(0.718/(2l)); of f_I (|p| >= 0.112 m) for |q2 - pi| <=
    2 asin(0.056/l). With an absolute margin of 0.004125 rad the external band is the paper's
    pi/15 (to 1e-6 rad); the relative margin 1 % gives 1.01 times the internal band."""
    text = PAPER.read_text()
    text = text.replace("""      - kind: joint
        joint: 2
        center: 0
        half_width: pi/15      # b_E1""", """      - kind: matched
        from: regions.desired.external[0]
        margin: {absolute: 0.004125}""")
    text = text.replace("""      - kind: joint
        joint: 2
        center: pi
        half_width: pi/10      # b_I11""", """      - kind: matched
        from: regions.desired.internal[0]
        margin: 0.01""")
    path = tmp_path / "p51_matched.yaml"
    path.write_text(text)
    spec = load_spec(str(path))
    ext, inn = spec.reaching
    l = spec.robot.links[0].length
    b_ext = 2 * math.acos(0.718 / (2 * l))
    b_int = 2 * math.asin(0.112 / 2 / l)
    assert isinstance(ext, JointRegion) and ext.side == "external" and ext.joint == 2
    assert ext.center == 0.0 and ext.half_width == pytest.approx(b_ext + 0.004125, abs=1e-12)
    assert ext.half_width == pytest.approx(math.pi / 15, abs=1e-6)
    assert isinstance(inn, JointRegion) and inn.side == "internal" and inn.joint == 2
    assert inn.center == pytest.approx(math.pi, abs=1e-12)
    assert inn.half_width == pytest.approx(1.01 * b_int, abs=1e-12)
    assert [r.key for r in spec.matched] == ["regions.reaching.external[0]",
                                             "regions.reaching.internal[0]"]
    assert spec.matched[1].margin == pytest.approx((0.01 * b_int,), abs=1e-12)
    # forward check with the kinematics: just outside each band x-feedback acts, inside the
    # band shrunk by the margin it is absent
    rng = np.random.default_rng(1)
    q1 = rng.uniform(-math.pi, math.pi, 200)

    def tip(q1v, q2v):
        return np.stack([l * np.cos(q1v) + l * np.cos(q1v + q2v),
                         l * np.sin(q1v) + l * np.sin(q1v + q2v)], axis=1)

    for reg, f_ok in ((ext, lambda X: f_se(X, (0, 0), (0.718, 0.718), 2) < 0),
                      (inn, lambda X: f_se(X, (0, 0), (0.112, 0.112), 2) > 0)):
        for sgn in (-1, 1):
            assert np.all(f_ok(tip(q1, reg.center + sgn * (reg.half_width + 1e-9))))
            m = spec.matched[0 if reg is ext else 1].margin[0]
            assert not np.any(f_ok(tip(q1, reg.center + sgn * (reg.half_width - m - 1e-9))))


# ----------------------------------------------------------------------------- image -> Cartesian
def test_internal_region_contains_the_occlusion_with_the_margin(spec_v):
    """r = p behind the occlusion of Sec. 5.2 seen by an anisotropic, rotated, flipped affine
    camera: the matched superellipse contains {f_I <= 0} + M and touches it."""
    reg = spec_v.reaching[1]
    assert isinstance(reg, SuperellipseRegion) and reg.side == "internal" and reg.order == 2
    rec = spec_v.matched[1]
    assert rec.source == "regions.desired.internal[0]" and not rec.absolute
    # the half-extent of the occlusion's image, by hand: the image of a unit ellipse under the
    # inverse camera K^-1 diag(b) has half-extents sqrt(sum_j (K^-1 diag(b))_kj^2)
    Kinv = np.linalg.inv(np.diag(CAM_A["scale"]) @ _rot(CAM_A["rotation"]))
    e = np.sqrt(np.sum((Kinv @ np.diag([1.12, 0.2])) ** 2, axis=1))
    np.testing.assert_allclose(rec.absent_extent, e, rtol=1e-5)
    np.testing.assert_allclose(rec.margin, 0.05 * np.array(rec.absent_extent), rtol=1e-12)
    fmin = _check_internal(reg, _psi_v, ((-0.22, 1.75), (1.12, 0.2), 2), rec.margin)
    assert 0 < fmin < 0.01


def test_external_box_lies_inside_the_field_of_view_with_the_margin(spec_v):
    reg = spec_v.reaching[0]
    assert isinstance(reg, BoxRegion) and reg.side == "external"
    rec = spec_v.matched[0]
    for k in range(2):
        assert reg.lower[k] < reg.center[k] < reg.upper[k]
        assert reg.center[k] == pytest.approx(0.5 * (reg.lower[k] + reg.upper[k]), abs=1e-12)
    inside, outside = _check_box(reg, _psi_v, ((-0.22, 0.55), (1.85, 1.85), 10), np.array(rec.margin))
    assert inside < 0 <= outside


def test_external_superellipse_shape(tmp_path):
    """shape: superellipse gives r-feedback outside a superellipse E (an expression region) with
    E + M inside f_E < 0."""
    reach = REACH_V.replace("margin: 0.05\n        k_r: 3.0e-7",
                            "margin: 0.05\n        shape: superellipse\n        order: 4\n"
                            "        k_r: 3.0e-7")
    spec = _spec_v(tmp_path, reach, "match_se")
    reg = spec.reaching[0]
    assert isinstance(reg, ExpressionRegion) and reg.side == "external"
    h = parse_expression(reg.expression, ["r1", "r2"])
    c0 = affine_inv(CAM_A, np.array([[-0.22, 0.55]]))[0]
    assert h.evaluate({"r1": c0[0], "r2": c0[1]}) < 0  # no r-feedback at the centre
    assert h.evaluate({"r1": c0[0] + 1.0, "r2": c0[1]}) > 0  # r-feedback far out
    # the boundary of E by bisection along rays from c0, then E + corners of M forward
    th = np.linspace(0, 2 * np.pi, 240, endpoint=False)
    B = []
    for t in th:
        u = np.array([math.cos(t), math.sin(t)])
        lo, hi = 0.0, 1.0
        for _ in range(45):
            mid = 0.5 * (lo + hi)
            p = c0 + mid * u
            lo, hi = (mid, hi) if h.evaluate({"r1": p[0], "r2": p[1]}) < 0 else (lo, mid)
        B.append(c0 + hi * u)
    B = np.array(B)
    m = np.array(spec.matched[0].margin)
    P = (B[:, None, :] + margin_grid(m, 3)[None]).reshape(-1, 2)
    fE = f_se(_psi_v(P), (-0.22, 0.55), (1.85, 1.85), 10)
    assert fE.max() < 0
    assert fE.max() > -0.02  # tight


def test_reference_level_contains_the_reference_region(tmp_path):
    """level: reference matches f_Ir <= 0 (semi-axes kappa_I b, Eq. 37) instead of f_I <= 0."""
    reach = REACH_V.replace("margin: 0.05\n        k_r: 1.0e-4",
                            "margin: 0.05\n        level: reference\n        k_r: 1.0e-4")
    spec = _spec_v(tmp_path, reach, "match_ref")
    reg = spec.reaching[1]
    fmin = _check_internal(reg, _psi_v, ((-0.22, 1.75), (1.25 * 1.12, 1.25 * 0.2), 2),
                           spec.matched[1].margin)
    assert 0 < fmin < 0.01
    assert spec.matched[1].level == "reference"


# ----------------------------------------------------------------------------- microscope -> wide image
def test_wide_image_regions_from_the_microscope_view(tmp_path):
    """r = image of a tilted pinhole wide camera, x = microscope (affine, px): both matched
    regions through r <- x = wide(microscope^-1(x)), absolute margins in pixels of r."""
    reach = """    external:
      - kind: matched
        from: regions.desired.external[0]
        margin: {absolute: 3}
        k_r: 1.0e-9
    internal:
      - kind: matched
        from: regions.desired.internal[0]
        margin: {absolute: 2}
        k_r: 1.0e-6
"""
    spec = _spec_px(tmp_path, reach)
    box, occ = spec.reaching
    assert spec.matched[0].margin == (3.0, 3.0) and spec.matched[1].margin == (2.0, 2.0)
    assert spec.matched[0].absolute
    inside, outside = _check_box(box, _psi_px, ((320, 240), (300, 220), 10), np.array([3.0, 3.0]))
    assert inside < 0 <= outside
    fmin = _check_internal(occ, _psi_px, ((320, 420), (150, 30), 2), (2.0, 2.0))
    assert 0 < fmin < 0.01
    assert "pinhole camera of r after the inverse affine camera of x" in spec.matched[0].nominal_map


# ----------------------------------------------------------------------------- several feature points
def test_matching_a_feature_point_of_several(tmp_path):
    """4-link arm, x = [elbow point (link 2), tip], r = tip: regions.desired[1].internal[0]
    is matched through the identity (Cartesian r and x of the same point)."""
    links = """robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
"""
    one = """    - external:
        - {{center: [0, 0], semi_axes: [{a}, {a}], order: 2, kappa: 0.8, k_x: 1,
           weight: {{semi_axes: [{c}, {c}], kappa: 0.8}}}}
      internal:
        - {{center: [{ic}, 0.3], semi_axes: [0.05, 0.03], order: 2, kappa: 1.5, k_x: 1, k_c: 0.1,
           weight: {{semi_axes: [0.12, 0.07], kappa: 0.7}}}}
      task: {{lower: [-0.5, -0.2], upper: [0.5, 0.7], k_T: 0.1}}
"""
    traj = '  - {constant: [0.0, 0.3], varying: ["0.02*cos(t)", "0.02*sin(t)"], period: 2*pi}\n'
    text = ("name: two_points\n" + links
            + "task:\n  r: {kind: cartesian}\n  x: {kind: cartesian, points: [{link: 2}, "
              "{link: 4}]}\npotential: {order: 4}\nregions:\n  reaching:\n    external: []\n"
              "    internal:\n      - kind: matched\n        from: regions.desired[1].internal[0]"
              "\n        margin: {absolute: 0.004}\n        k_r: 1\n  desired:\n"
            + one.format(a=0.55, c=0.4, ic=0.2) + one.format(a=0.95, c=0.7, ic=-0.25)
            + "trajectory:\n" + traj * 2
            + "controller: {k_p: 1, alpha_x: 1, alpha_r: 1, K_s: [0.01, 0.01, 0.01, 0.01]}\n"
              "adaptation: {L_d: [0.01]}\nsimulation: {q0: [0.5, 0.5, 0.5, 0.5], duration: 1, "
              "rate_hz: 1000}\n")
    path = tmp_path / "two.yaml"
    path.write_text(text)
    spec = load_spec(str(path))
    reg = spec.reaching[0]
    assert isinstance(reg, SuperellipseRegion)
    fmin = _check_internal(reg, lambda R: R, ((-0.25, 0.3), (0.05, 0.03), 2), (0.004, 0.004))
    assert 0 < fmin < 0.01
    # by hand: the grown ellipse reaches b_k + m along axis k; a containing ellipse of the
    # shape b + m scaled by hand bounds the area of the smallest one from above
    b, m = np.array([0.05, 0.03]), 0.004
    np.testing.assert_allclose(reg.center, (-0.25, 0.3), atol=1e-6)
    assert np.all(np.array(reg.semi_axes) >= b + m - 1e-12)
    grown = (se_boundary((0, 0), b, 2)[:, None, :] + margin_grid((m, m), 3)[None]).reshape(-1, 2)
    lam = math.sqrt(f_se(grown, (0, 0), b + m, 2).max() + 1)
    assert np.prod(reg.semi_axes) <= lam**2 * np.prod(b + m)
    # feature 0 (the elbow point) is not the point r: a clear error
    bad = path.read_text().replace("regions.desired[1].internal[0]", "regions.desired[0].internal[0]")
    path.write_text(bad)
    with pytest.raises(SpecError, match="same point of the robot"):
        load_spec(str(path))


# ----------------------------------------------------------------------------- the pipeline sees a region
def test_the_model_sees_the_resolved_regions(tmp_path, spec_v):
    """A spec with the resolved regions typed in by hand builds the same P_R."""
    box, occ = spec_v.reaching
    reach = (f"    external:\n      - {{kind: box, center: {list(box.center)}, lower: "
             f"{list(box.lower)}, upper: {list(box.upper)}, k_r: 3.0e-7}}\n"
             f"    internal:\n      - {{kind: superellipse, center: {list(occ.center)}, "
             f"semi_axes: {list(occ.semi_axes)}, order: 2, k_r: 1.0e-4}}\n")
    typed = _spec_v(tmp_path, reach, "typed")
    assert typed.reaching == spec_v.reaching and typed.matched == ()
    a, b = build(spec_v)["potential_r"], build(typed)["potential_r"]
    for r in np.random.default_rng(2).uniform([-0.6, -0.2], [-0.2, 0.5], (50, 2)):
        assert float(a(r)[0]) == float(b(r)[0])


# ----------------------------------------------------------------------------- errors
ERRORS = [
    ("from: regions.desired.internal[0]", "from: regions.desired.internal[2]",
     "regions.reaching.internal[0].from", "found 'regions.desired.internal[2]'"),
    ("from: regions.desired.internal[0]", "from: regions.desired[0].internal[0]",
     "regions.reaching.internal[0].from", "one of regions.desired.external[0], regions.desired.internal[0]"),
    ("from: regions.desired.internal[0]", "from: regions.desired.external[0]",
     "regions.reaching.internal[0].from", "an internal r-region matches an internal x-region"),
    ("from: regions.desired.internal[0]", "from: 3",
     "regions.reaching.internal[0].from", "expected the key path of an x-region"),
    ("margin: 0.05\n        k_r: 1.0e-4", "margin: 0\n        k_r: 1.0e-4",
     "regions.reaching.internal[0].margin", "margin > 0"),
    ("margin: 0.05\n        k_r: 1.0e-4", "margin: {absolute: 1, relative: 1}\n        k_r: 1.0e-4",
     "regions.reaching.internal[0].margin", "exactly one of 'relative', 'absolute'"),
    ("margin: 0.05\n        k_r: 1.0e-4", "margin: 0.05\n        shape: box\n        k_r: 1.0e-4",
     "regions.reaching.internal[0].shape", "can only be external"),
    ("margin: 0.05\n        k_r: 3.0e-7", "margin: 0.05\n        order: 4\n        k_r: 3.0e-7",
     "regions.reaching.external[0].order", "only used with shape 'superellipse'"),
    ("margin: 0.05\n        k_r: 3.0e-7", "margin: 0.95\n        k_r: 3.0e-7",
     "regions.reaching.external[0].margin", "does not fit inside the image"),
    ("margin: 0.05\n        k_r: 3.0e-7", "margin: 0.05\n        level: inner\n        k_r: 3.0e-7",
     "regions.reaching.external[0].level", "expected one of 'region', 'reference'"),
]


@pytest.mark.parametrize("old,new,key,message", ERRORS)
def test_bad_matched_entries_give_one_located_error(tmp_path, old, new, key, message):
    assert old in REACH_V
    reach = REACH_V.replace(old, new, 1)
    path = _write(tmp_path, "bad", "  r: {kind: cartesian}\n  x: {kind: image, camera: "
                  + _cam_yaml("affine", CAM_A) + "}\n", reach, DESIRED_V)
    with pytest.raises(SpecError) as ei:
        load_spec(str(path))
    err = ei.value
    assert err.key == key, err.one_line()
    assert message in err.message, err.one_line()
    # the line: the first "<last key>:" after the "<side>:" list of regions.reaching
    lines = path.read_text().splitlines()
    side = key.split(".")[2].split("[")[0]
    start = next(k for k, ln in enumerate(lines) if ln.strip() == f"{side}:")
    last = key.rsplit(".", 1)[1]
    want = next(k for k in range(start, len(lines)) if lines[k].strip().startswith(f"{last}:"))
    assert err.line == want + 1, err.one_line()
    assert "\n" not in err.one_line() and err.one_line().startswith(f"{path}:{err.line}: {key}: ")


def test_unmatchable_maps_are_rejected(tmp_path):
    # a field of view reaching the horizon of a tilted pinhole camera: unbounded image in r
    cam = dict(CAM_WIDE, rpy=(math.pi - 1.35, 0.0, 0.0))  # horizon at v = 410 px
    task = (f"  r: {{kind: cartesian}}\n  x: {{kind: image, camera: {_cam_yaml('pinhole', cam)}}}\n")
    reach = "    external:\n      - {kind: matched, from: 'regions.desired.external[0]', margin: 0.05, k_r: 1}\n"
    with pytest.raises(SpecError, match="horizon"):
        load_spec(str(_write(tmp_path, "horizon", task, reach, DESIRED_PX)))
    # a tool offset on r but not on x: different points
    task = ("  r: {kind: cartesian, tool: [0.05, 0]}\n  x: {kind: image, camera: "
            + _cam_yaml("affine", CAM_A) + "}\n")
    with pytest.raises(SpecError, match="same point of the robot") as ei:
        load_spec(str(_write(tmp_path, "points", task, REACH_V, DESIRED_V)))
    assert ei.value.key == "regions.reaching.external[0].from"
    # joint r, x = the point at the end of link 1 of a 3-link arm: |x| depends on no joint...
    # and the tip of a 3-link arm: |x| depends on q2 and q3 together (not a band of one joint)
    text = PAPER.read_text().replace(
        "    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}",
        "    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}\n"
        "    - {length: 0.1, mass: 0.2, com: [0.05, 0.0], inertia: 0.001}")
    text = text.replace("""      - kind: joint
        joint: 2
        center: pi
        half_width: pi/10      # b_I11""", """      - kind: matched
        from: regions.desired.internal[0]
        margin: 0.01""")
    text = text.replace("K_s: [0.01, 0.01]", "K_s: [0.01, 0.01, 0.01]")
    text = text.replace("q0: [1.6266085, 0.0270418]", "q0: [1.6, 0.03, 0.0]")
    text = text.replace("qd0: [0.0, 0.0]", "qd0: [0.0, 0.0, 0.0]")
    text = text.replace("""    - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}""",
                        """    - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}
    - {mass: 0.2, com: [0.05, 0.0], inertia: 0.001}""")
    path = tmp_path / "three.yaml"
    path.write_text(text)
    with pytest.raises(SpecError, match="not a band of one joint") as ei:
        load_spec(str(path))
    assert ei.value.key == "regions.reaching.internal[0].from"
    assert "q2, q3" in ei.value.message


# ----------------------------------------------------------------------------- the semantics
def test_x_feedback_of_an_internal_region_is_absent_exactly_where_f_I_le_0():
    """What an internal matched region must cover (matching module docstring): by Eq. (38)
    P_I is 0 with zero gradient where f_I <= 0 and rises between f_I = 0 and the reference
    boundary f_Ir = 0, so in Eq. (40) Delta eps_x vanishes inside f_I <= 0 and not in the band
    f_I > 0 > f_Ir. Checked on the 5.1 model (internal circle 0.112 m, kappa_I = 1.5) along
    rays from its centre, with x_d far away (P_T active everywhere in between)."""
    model = build(load_spec(str(PAPER)))
    pot = model["potential_x"]
    b, kappa = 0.112, 1.5
    xd = np.array([-0.35, 0.13])
    rng = np.random.default_rng(3)
    for th in rng.uniform(0, 2 * np.pi, 40):
        u = np.array([math.cos(th), math.sin(th)])
        inside = [np.linalg.norm(np.array(pot(rad * u, xd)[1])) for rad in
                  np.linspace(0, b, 12)[:-1]]
        band = [np.linalg.norm(np.array(pot(rad * u, xd)[1])) for rad in
                np.linspace(b, kappa * b, 12)[1:-1]]
        assert max(inside) == 0.0
        assert min(band) > 0.0
