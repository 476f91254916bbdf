"""`regfb lint` (regfb_codegen.checks.lint): the theorem's conditions, checked by sampling.

Every seeded defect of ``tests/lint_specs/`` must be found, and its witness is checked
independently of the lint: the 2-link kinematics, the region functions and the task function are
written out here from the spec's numbers (only x_d, A and w come from the model's ``desired`` and
``weight`` functions). The correct spec passes with no violation but det_B, which is real: the
steep weight bands make det(I - J^+ A J) = 1 - dw/dx' u negative (README, "Known limits").
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from regfb_codegen import build, load_spec
from regfb_codegen.checks.lint import CONDITIONS, SEVERITIES, Finding, LintReport, lint
from regfb_codegen.errors import SpecError

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_5_1_singularity.yaml"
LINT_SPECS = ROOT / "tests" / "lint_specs"
NAMES = ("correct", "weight_inside_reference", "gap", "task_region_missing",
         "weight_beyond_reference", "singular_x_region")

_cache: dict[str, tuple[object, LintReport]] = {}


def _run(name: str) -> tuple[object, LintReport]:
    """(model, report) for a lint spec name or "paper" (cached)."""
    if name not in _cache:
        path = PAPER if name == "paper" else LINT_SPECS / f"{name}.yaml"
        model = build(load_spec(str(path)))
        _cache[name] = (model, lint(model))
    return _cache[name]


def _violated(rep: LintReport) -> set[str]:
    return {f.condition for f in rep.violations()}


def _one(rep: LintReport, condition: str, severity: str) -> Finding:
    found = [f for f in rep.by_condition(condition) if f.severity == severity]
    assert found, f"no {severity} for {condition}: {[f.message for f in rep.findings]}"
    return found[0]


# -- independent 2-link formulas (Sec. 5.1: l1 = l2, r = q, x = tip) -------------------------
def _links(model) -> tuple[float, float]:
    a, b = model.spec.robot.links
    return a.length, b.length


def _fk(model, q) -> np.ndarray:
    l1, l2 = _links(model)
    return np.array([l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
                     l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1])])


def _jac(model, q) -> np.ndarray:
    l1, l2 = _links(model)
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def _ext(model):
    return model.spec.features[0].external


def _f_circle(x, center, radius) -> float:  # Eqs. (24)-(25), (34): |x - c|^2 / R^2 - 1
    return float(np.sum((np.asarray(x) - np.asarray(center)) ** 2) / radius**2 - 1)


def _h_joint(model, q, side: str) -> float:  # Eqs. (7)-(8)
    reg = [r for r in model.spec.reaching if r.side == side][0]
    e = (q[reg.joint - 1] - reg.center) ** 2 - reg.half_width**2
    return -e if side == "external" else e


def _x_d(model, x, t) -> np.ndarray:
    return np.array(model["desired"](x, t)[0]).ravel()


def _f_task(model, x, t) -> float:  # Eq. (27), per-side boundaries
    task = model.spec.features[0].task
    xd = _x_d(model, x, t)
    xb = np.where(np.asarray(x) <= xd, task.lower, task.upper)
    return float(np.sum((np.asarray(x) - xd) ** 2 / (xb - xd) ** 2) - 1)


def _g(model, q, t) -> np.ndarray:
    """k_p (alpha_x J_x' Delta eps_x + alpha_r J_r' Delta eps_r) with x_d = x_d(x(q), t)."""
    c = model.spec.controller
    x = _fk(model, q)
    de_x = np.array(model["potential_x"](x, _x_d(model, x, t))[1]).ravel()
    de_r = np.array(model["potential_r"](np.asarray(q))[1]).ravel()
    return c.k_p * (c.alpha_x * _jac(model, q).T @ de_x + c.alpha_r * de_r)


def _check_q_x(model, f: Finding) -> tuple[np.ndarray, np.ndarray]:
    q, x = np.array(f.witness["q"]), np.array(f.witness["x"])
    np.testing.assert_allclose(_fk(model, q), x, atol=1e-9)
    return q, x


# -- the specs ---------------------------------------------------------------------------------
#: what each lint spec changes in the committed 5.1 spec
CHANGES = {
    "weight_inside_reference": {"weight"},
    "correct": {"weight", "task"},
    "gap": {"weight", "task", "joint region"},
    "task_region_missing": {"weight", "task"},
    "weight_beyond_reference": {"task"},
    "singular_x_region": {"weight", "task", "semi_axes"},
}


@pytest.mark.parametrize("name", NAMES)
def test_lint_specs_are_the_5_1_spec_with_the_marked_changes(name):
    """Each lint spec equals the committed 5.1 spec except for the lines marked LINT:."""
    paper = yaml.safe_load(PAPER.read_text())
    text = (LINT_SPECS / f"{name}.yaml").read_text()
    spec = yaml.safe_load(text)
    ext_s, ext_p = spec["regions"]["desired"]["external"][0], paper["regions"]["desired"]["external"][0]
    parts = {
        "weight": (ext_s, ext_p, "weight"),
        "semi_axes": (ext_s, ext_p, "semi_axes"),
        "task": (spec["regions"]["desired"], paper["regions"]["desired"], "task"),
        "joint region": (spec["regions"], paper["regions"], "reaching"),
    }
    changed = set()
    for key, (a, b, k) in parts.items():
        if a[k] != b[k]:
            changed.add(key)
            a[k] = b[k]
    assert changed == CHANGES[name]
    spec.pop("name"), paper.pop("name")
    paper.pop("lint")  # the 5.1 waivers: the lint specs show their findings unwaived
    assert spec == paper
    assert sum("# LINT:" in ln for ln in text.splitlines()) >= len(changed)


def test_the_loader_rejects_the_weight_region_beyond_the_reference_region_without_the_flag(
        tmp_path):
    text = (LINT_SPECS / "weight_beyond_reference.yaml").read_text()
    assert "beyond_reference_region: true" in text
    bad = tmp_path / "no_flag.yaml"
    bad.write_text(text.replace(", beyond_reference_region: true", ""))
    with pytest.raises(SpecError, match="inside the reference region"):
        load_spec(str(bad))


# -- the correct spec ---------------------------------------------------------------------------
def test_the_correct_spec_has_no_violation_but_the_real_det_B():
    model, rep = _run("correct")
    assert _violated(rep) <= {"det_B"}
    for cond in ("coverage", "task_region", "conditioning_x", "conditioning_r"):
        assert all(f.severity == "info" for f in rep.by_condition(cond)), cond
    assert all(f.severity == "info" for f in rep.by_condition("overlap"))
    assert all(f.severity == "info" for f in rep.by_condition("weight_region"))
    # det_B is real: recompute det(I - J^+ A J) at the witness from the analytic Jacobian
    for f in rep.by_condition("det_B"):
        assert f.severity == "violation"
        q, x = _check_q_x(model, f)
        t = f.witness["t"]
        J = _jac(model, q)
        A = np.array(model["desired"](x, t)[2])
        det = np.linalg.det(np.eye(2) - np.linalg.pinv(J) @ A @ J)
        assert det == pytest.approx(f.measured["det_B"], abs=1e-9)
        assert det <= 0.05
        assert float(np.array(model["weight"](x)[0]).ravel()[0]) > 0
        diag = model["diagnostics"](q, np.zeros(2), t, model.theta_hat0, model.theta_true)
        assert float(diag[12]) == pytest.approx(det, abs=1e-9)
    assert {f.measured["band"].split(" of ")[0] for f in rep.by_condition("det_B")} == {
        "external weight band", "weight band"}


def test_the_overlap_margins_match_the_geometry_of_the_5_1_arm():
    """Reach at q2 = pi/15 is 2 l cos(pi/30) = 0.71785 m: the joint region enters the Cartesian
    region |p| <= 0.718 m by 0.15 mm; |p| = 0.718 m is q2 = 0.2053 < pi/15 = 0.2094 (margins are
    first-order distances g / |grad g|)."""
    model, rep = _run("correct")
    l1, _ = _links(model)
    by = {f.measured["boundary"]: f for f in rep.by_condition("overlap")}
    ext = by["reaching.external[0]"]
    assert ext.measured["min_margin_x"] == pytest.approx(0.718 - 2 * l1 * math.cos(math.pi / 30),
                                                         rel=1e-3)
    q2, b = 2 * math.acos(0.718 / (2 * l1)), math.pi / 15
    fe = by["desired.external[0].f_E"]
    # first-order distance h / |dh/dr| = (b^2 - q2^2) / (2 q2) (1 % above b - q2 here)
    assert fe.measured["min_margin_r"] == pytest.approx((b * b - q2 * q2) / (2 * q2), rel=1e-3)
    assert _h_joint(model, fe.witness["q"], "external") > 0


def test_the_equilibria_of_the_correct_spec_are_classified():
    """The Remark 5(iv) saddle is info; the tops of the joint-space potentials (q2 = 0 and
    q2 = pi, where grad h = 0) are unstable (warning); no spurious minimum."""
    model, rep = _run("correct")
    eq = rep.by_condition("equilibrium")
    kinds = {f.measured["kind"]: f for f in eq}
    assert "minimum" not in kinds and "singular" not in kinds
    saddle = kinds["saddle_5iv"]
    assert saddle.severity == "info"
    q, x = _check_q_x(model, saddle)
    b = model.spec.features[0].internal[0]
    r = np.linalg.norm(x - np.array(b.center))
    assert b.semi_axes[0] <= r < b.kappa * b.semi_axes[0]  # f_I >= 0 > f_Ir
    assert np.linalg.norm(_g(model, q, saddle.witness["t"])) < 1e-12
    assert min(saddle.measured["hessian_eigenvalues"]) < 0 < max(
        saddle.measured["hessian_eigenvalues"])
    tops = {round(abs(f.witness["q"][1]), 6) for f in eq if f.measured["kind"] == "unstable"}
    assert tops == {0.0, round(math.pi, 6)}
    for f in eq:
        if f.measured["kind"] == "unstable":
            assert f.severity == "warning"
            q = np.array(f.witness["q"])
            assert np.linalg.norm(_g(model, q, f.witness["t"])) == 0.0


def test_the_flat_band_after_the_joint_region_is_a_plateau_warning():
    model, rep = _run("correct")
    pl = [f for f in rep.by_condition("plateau") if f.severity == "warning"]
    band = [f for f in pl
            if any(0.19 < lo < 0.22 and 0.3 < hi < 0.5 for lo, hi in f.measured["intervals"][1])]
    assert len(band) == 1, [f.message for f in pl]
    f = band[0]
    q, x = _check_q_x(model, f)
    assert _h_joint(model, q, "external") < 1e-3  # just outside / at the joint region
    assert _f_circle(x, _ext(model).center, _ext(model).semi_axes[0]) < 0  # inside f_E <= 0
    assert np.linalg.norm(_g(model, q, 0.0)) < f.measured["threshold"]


# -- seeded defects --------------------------------------------------------------------------------
def test_a_gap_between_the_regions_is_found():
    model, rep = _run("gap")
    assert _violated(rep) == {"coverage", "overlap", "det_B"}
    f = _one(rep, "coverage", "violation")
    q, x = _check_q_x(model, f)
    assert _h_joint(model, q, "external") < 0 and _h_joint(model, q, "internal") > 0
    assert _f_circle(x, _ext(model).center, _ext(model).semi_axes[0]) > 0
    ov = {g.measured["boundary"]: g for g in rep.by_condition("overlap")}
    r_side = ov["reaching.external[0]"]
    assert r_side.severity == "violation"
    q, x = _check_q_x(model, r_side)
    assert _h_joint(model, q, "external") == pytest.approx(0.0, abs=1e-9)
    assert _f_circle(x, _ext(model).center, _ext(model).semi_axes[0]) > 0
    x_side = ov["desired.external[0].f_E"]
    assert x_side.severity == "violation"
    q, x = _check_q_x(model, x_side)
    assert _f_circle(x, _ext(model).center, _ext(model).semi_axes[0]) == pytest.approx(0, abs=1e-9)
    assert _h_joint(model, q, "external") < 0
    # the correct spec has no gap
    assert _run("correct")[1].by_condition("coverage")[0].severity == "info"


def test_a_task_region_missing_part_of_the_reference_region_is_found():
    model, rep = _run("task_region_missing")
    assert _violated(rep) == {"task_region", "det_B"}
    f = _one(rep, "task_region", "violation")
    q, x = _check_q_x(model, f)
    e = _ext(model)
    assert _f_circle(x, e.center, e.kappa * e.semi_axes[0]) <= 1e-12  # in the reference region
    assert x[0] < model.spec.features[0].task.lower[0]  # left of the cut at -0.46
    assert _f_task(model, x, f.witness["t"]) == pytest.approx(f.measured["f_T"], abs=1e-9)
    assert _f_task(model, x, f.witness["t"]) > 0


def test_a_weight_region_beyond_the_reference_region_is_a_warning_with_its_consequence():
    model, rep = _run("weight_beyond_reference")
    assert _violated(rep) == {"det_B"}
    f = _one(rep, "weight_region", "warning")
    assert f.measured["opt_out"] is True
    q, x = _check_q_x(model, f)
    e = _ext(model)
    assert _f_circle(x, e.center, e.kappa * e.semi_axes[0]) > 0  # outside the reference region
    assert float(np.array(model["weight"](x)[0]).ravel()[0]) > 0
    # consequence: |dP_E/dx| of Eq. (35) at the reported point, by central differences
    N = model.spec.N
    xg = np.array(f.measured["max_grad_x"])

    def p_e(v):
        fe = _f_circle(v, e.center, e.semi_axes[0])
        c = (e.kappa**e.order - 1.0) ** N
        return e.k_x / N**2 * min(0.0, min(0.0, fe) ** N - c) ** N

    h = 1e-7
    grad = [(p_e(xg + h * d) - p_e(xg - h * d)) / (2 * h) for d in np.eye(2)]
    assert np.linalg.norm(grad) == pytest.approx(f.measured["max_grad"], rel=1e-5)
    assert float(np.array(model["weight"](xg)[0]).ravel()[0]) > 0
    assert f.measured["max_grad"] > 0.1


def test_a_singular_jacobian_inside_the_x_region_is_found():
    model, rep = _run("singular_x_region")
    assert _violated(rep) <= {"conditioning_x", "det_B", "equilibrium"}
    f = _one(rep, "conditioning_x", "violation")
    q, x = _check_q_x(model, f)
    s = np.linalg.svd(_jac(model, q), compute_uv=False)
    assert s[-1] / s[0] < 1e-3
    assert s[-1] / s[0] == pytest.approx(f.measured["min_ratio"], rel=1e-3, abs=1e-9)
    assert abs(q[1]) < 1e-3  # the outstretched arm
    assert _f_circle(x, _ext(model).center, _ext(model).semi_axes[0]) < 0  # x-feedback acts
    # at q2 = 0 the x-error is absorbed by J_x: an equilibrium the lint reports as a violation
    sing = [g for g in rep.by_condition("equilibrium") if g.measured["kind"] == "singular"]
    assert sing and sing[0].severity == "violation"
    qs = np.array(sing[0].witness["q"])
    assert abs(qs[1]) < 1e-6 and np.linalg.norm(sing[0].measured["de_x"]) > 0
    assert np.linalg.norm(_g(model, qs, sing[0].witness["t"])) < 1e-12


# -- the paper's own parameters ------------------------------------------------------------------
def test_the_paper_spec_misses_remark_5ii_and_det_B_and_warns_about_eq_47():
    """On the committed 5.1 spec: the task region p_b = +-0.51 m does not contain the reference
    region |p| <= 0.4667 m (lower right part, at every t); det_B < 0 in both weight bands; the
    weight band beyond the reference region (accepted by the flag) is a warning."""
    model, rep = _run("paper")
    assert _violated(rep) == {"task_region", "det_B"}
    f = _one(rep, "task_region", "violation")
    q, x = _check_q_x(model, f)
    e = _ext(model)
    assert _f_circle(x, e.center, e.kappa * e.semi_axes[0]) <= 1e-12
    assert _f_task(model, x, f.witness["t"]) > 0.2
    assert f.measured["max_min_over_t"] > 0  # outside the task region at every t
    w = _one(rep, "weight_region", "warning")
    assert w.measured["opt_out"] and w.measured["w"] == pytest.approx(1.0)
    assert _f_circle(np.array(w.witness["x"]), e.center, e.kappa * e.semi_axes[0]) > 0
    assert min(g.measured["det_B"] for g in rep.by_condition("det_B")) < 0


def test_the_eq_47_variant_of_the_paper_spec_still_misses_remark_5ii():
    model, rep = _run("weight_inside_reference")
    assert _violated(rep) == {"task_region", "det_B"}
    assert all(f.severity == "info" for f in rep.by_condition("weight_region"))
    f = _one(rep, "task_region", "violation")
    # with w = 0 near the reference boundary x_d = x_c: the point is outside at every t, and at
    # rest there both regional errors vanish (a flat patch of equilibria, reported as plateau)
    assert f.measured["max_min_over_t"] > 0.1
    patches = [g for g in rep.by_condition("plateau") if "f_Er <> 0" in g.message
               or "f_Er <= 0" in g.message]
    assert patches


# -- the report ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ("paper",) + NAMES)
def test_the_report_api(name):
    # (how long the lint takes is measured by the benchmark, not asserted here)
    _, rep = _run(name)
    d = json.loads(json.dumps(rep.as_dict()))
    assert d["ok"] is rep.ok is (not [f for f in rep.violations() if f.waived is None])
    assert d["counts"] == rep.counts()
    for f in rep.findings:
        assert f.condition in CONDITIONS and f.severity in SEVERITIES
        assert set(f.witness) == {"q", "x", "t"}
    conds = {f.condition for f in rep.findings}
    assert conds == set(CONDITIONS)  # every condition is reported, if only as info
    lines = rep.lines()
    assert lines[0].startswith(f"lint {rep.spec}:")
    assert lines[-1].startswith("OK" if rep.ok else "VIOLATIONS")
    assert sum("VIOLATION " in ln for ln in lines) == rep.counts()["violation"]


def test_the_lint_is_deterministic_and_validates_its_options():
    model, rep = _run("correct")
    again = lint(model)
    strip = [(f.condition, f.severity, f.message, f.witness) for f in rep.findings]
    assert strip == [(f.condition, f.severity, f.message, f.witness) for f in again.findings]
    with pytest.raises(ValueError, match="q_range"):
        lint(model, q_range=[(0.0, 1.0)])
    with pytest.raises(ValueError, match="unstable_severity"):
        lint(model, unstable_severity="fatal")
    strict = lint(model, samples=1000, unstable_severity="violation")
    assert "equilibrium" in _violated(strict)


# -- cameras and several feature points (docs/spec.md, task) -------------------------------------
# tests/lint_specs/image_fov.yaml (Sec. 5.2: x = image, affine camera; r = p, matched regions),
# pinhole_behind.yaml (a tilted pinhole camera) and two_points.yaml (m = 2, 4-link arm). The
# witnesses are checked with hand-written kinematics and cameras.
CAMERA_NAMES = ("image_fov", "pinhole_behind", "two_points")
_cam_cache: dict[str, tuple[object, LintReport]] = {}


def _run_cam(name: str) -> tuple[object, LintReport]:
    if name not in _cam_cache:
        model = build(load_spec(str(LINT_SPECS / f"{name}.yaml")))
        _cam_cache[name] = (model, lint(model, samples=4000 if name == "image_fov" else 2000))
    return _cam_cache[name]


def _planar_points(model, q) -> list[np.ndarray]:
    """End points of every link of a planar chain (x along each link), by hand."""
    out, p, phi = [], np.zeros(2), 0.0
    for link, qi in zip(model.spec.robot.links, q, strict=True):
        phi += qi
        p = p + link.length * np.array([math.cos(phi), math.sin(phi)])
        out.append(p)
    return out


def _planar_jac(model, q, upto: int) -> np.ndarray:
    """d p_upto / dq for a planar chain: column k = sum_{j >= k, j < upto} l_j (-sin, cos)."""
    phis = np.cumsum(q)
    ls = [lk.length for lk in model.spec.robot.links]
    J = np.zeros((2, len(q)))
    for k in range(upto):
        for j in range(k, upto):
            J[:, k] += ls[j] * np.array([-math.sin(phis[j]), math.cos(phis[j])])
    return J


def _affine(cam, p) -> np.ndarray:  # x = diag(scale) Rot(rotation) p + offset
    c, s = math.cos(cam.rotation), math.sin(cam.rotation)
    return np.diag(cam.scale) @ np.array([[c, -s], [s, c]]) @ np.asarray(p) + np.array(cam.offset)


def _se(x, c, a, n) -> float:  # Eqs. (22), (23), (34)
    return float(np.sum(((np.asarray(x) - np.asarray(c)) / np.asarray(a)) ** n) - 1)


def _f_task_block(model, x_full, t, i) -> float:  # Eq. (27) for feature i
    task = model.spec.features[i].task
    xd = np.array(model["desired"](x_full, t)[0]).ravel()
    blk = slice(2 * i, 2 * i + 2)
    x, d = np.asarray(x_full)[blk], xd[blk]
    xb = np.where(x <= d, task.lower, task.upper)
    return float(np.sum((x - d) ** 2 / (xb - d) ** 2) - 1)


@pytest.mark.parametrize("name", CAMERA_NAMES)
def test_camera_and_multi_point_reports(name):
    _, rep = _run_cam(name)
    assert {f.condition for f in rep.findings} == set(CONDITIONS)
    d = json.loads(json.dumps(rep.as_dict()))
    assert d["ok"] is rep.ok
    for f in rep.findings:
        assert set(f.witness) == {"q", "x", "t"}


def test_the_task_region_of_sec_5_2_reaches_outside_the_field_of_view():
    """The printed task region (x_b = -1.72/1.78 V, -1.45/2.25 V) reaches 0.15 V beyond the
    field of view (h in [-2.07, 1.63] V, v in [-1.30, 2.40] V): x-feedback where the camera does
    not see the tip. Witness: hand kinematics and camera; the depth by hand along rays."""
    model, rep = _run_cam("image_fov")
    f = _one(rep, "task_inside_external", "violation")
    q, x, t = np.array(f.witness["q"]), np.array(f.witness["x"]), f.witness["t"]
    cam = model.spec.x.camera
    np.testing.assert_allclose(_affine(cam, _planar_points(model, q)[-1]), x, atol=1e-9)
    e = _ext(model)
    assert _se(x, e.center, e.semi_axes, e.order) > 0  # outside the field of view
    assert _f_task_block(model, x, t, 0) < 0  # inside the task region: P_T has a gradient
    # outside f_E, w = 0 (c = 1.2 V < a), so x_d = x_c and the task region is fixed there: its
    # farthest excursion beyond f_E = 0 along rays from the centre, by hand
    task = model.spec.features[0].task
    xc = np.array(model.spec.features[0].trajectory.constant)
    th = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    semi = np.where(u < 0, xc - np.array(task.lower), np.array(task.upper) - xc)
    B = xc + u * semi  # boundary of the task ellipse (Eq. 27, per-side semi-axes)
    rad = np.linalg.norm(B - np.array(e.center), axis=1)
    fe = np.sum(((B - np.array(e.center)) / np.array(e.semi_axes)) ** e.order, axis=1)
    excess = np.where(fe > 1, rad * (1 - fe ** (-1 / e.order)), 0).max()
    assert excess == pytest.approx(0.15, abs=2e-3)
    assert f.measured["depth"] == pytest.approx(excess, rel=5e-3)


def test_image_jacobian_factors_and_matched_overlap():
    """conditioning_x splits J_x = (dx/dp) J_p: the affine camera factor has sigma ratio
    25/28 (its scales); the overlap margins at the x-boundaries are at least the matched margin
    (an independent check of regfb_codegen.symbolic.matching by the lint's own region functions)."""
    model, rep = _run_cam("image_fov")
    c = rep.by_condition("conditioning_x")[0]
    assert c.measured["camera_factor_ratio"] == pytest.approx([25 / 28], rel=1e-12)
    q = np.array(c.witness["q"])
    s = np.linalg.svd(_planar_jac(model, q, 2), compute_uv=False)
    assert c.measured["point_jacobian_ratio"][0] == pytest.approx(s[-1] / s[0], rel=1e-9)
    by = {f.measured["boundary"]: f for f in rep.by_condition("overlap") if "boundary" in f.measured}
    for label, rec in (("desired.external[0].f_E", model.spec.matched[0]),
                       ("desired.internal[0].f_I", model.spec.matched[1])):
        f = by[label]
        assert f.severity == "info"
        assert f.measured["min_margin_r"] >= 0.9 * min(rec.margin)


def test_a_point_behind_a_pinhole_camera_is_found():
    model, rep = _run_cam("pinhole_behind")
    f = _one(rep, "camera_depth", "violation")
    q, x = np.array(f.witness["q"]), np.array(f.witness["x"])
    cam = model.spec.x.camera
    # hand: R = Rz Ry Rx, depth Z = (R e3) . (p - o), image [f X/Z + c]
    r, p_, y = cam.rpy
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(p_), 0, math.sin(p_)], [0, 1, 0], [-math.sin(p_), 0, math.cos(p_)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    R = Rz @ Ry @ Rx
    tip = np.append(_planar_points(model, q)[-1], 0.0)
    pc = R.T @ (tip - np.array(cam.position))
    assert pc[2] == pytest.approx(f.measured["depth"], abs=1e-12)
    assert pc[2] < 0 and tip[0] < 0.3 - 0.25 * math.tan(math.pi / 6) + 1e-12
    img = np.array([cam.focal[0] * pc[0] / pc[2] + cam.principal[0],
                    cam.focal[1] * pc[1] / pc[2] + cam.principal[1]])
    np.testing.assert_allclose(img, x, rtol=1e-12)
    e = _ext(model)
    assert _se(x, e.center, e.semi_axes, e.order) < 0  # the mirrored image is in the region


def test_several_feature_points_are_checked_per_point():
    """m = 2: the seeded defect (feature 1's task region misses its reference region) is
    reported for feature 1 with a reachable witness (only that point is targeted by the inverse
    kinematics); J_x is checked whole and per point; A of Eq. 52 per point in det_B."""
    model, rep = _run_cam("two_points")
    assert [type(r).__name__ for r in model.spec.reaching] == ["JointRegion", "JointRegion"]
    tr = {f.measured["feature"]: f for f in rep.by_condition("task_region")}
    assert tr[0].severity == "info" and tr[1].severity == "violation"
    f = tr[1]
    q, x, t = np.array(f.witness["q"]), np.array(f.witness["x"]), f.witness["t"]
    p1, p2 = _planar_points(model, q)[1], _planar_points(model, q)[3]
    np.testing.assert_allclose(np.concatenate([p1, p2]), x, atol=1e-9)
    e1 = model.spec.features[1].external
    assert _se(x[2:], e1.center, np.array(e1.semi_axes) * e1.kappa, e1.order) <= 1e-12
    assert _f_task_block(model, x, t, 1) == pytest.approx(f.measured["f_T"], abs=1e-9)
    assert _f_task_block(model, x, t, 1) > 0
    # labels name the feature point
    names = {g.measured.get("boundary") for g in rep.by_condition("overlap")}
    assert "desired[0].external[0].f_E" in names and "desired[0].internal[0].f_I" in names
    # conditioning: the whole J_x (4 x 4, singular at q4 = 0) and each point's rows
    cx = rep.by_condition("conditioning_x")
    whole = [g for g in cx if "feature" not in g.measured]
    assert len(whole) == 1 and whole[0].severity == "violation"
    qw = np.array(whole[0].witness["q"])
    J = np.vstack([_planar_jac(model, qw, 2), _planar_jac(model, qw, 4)])
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[-1] / sv[0] == pytest.approx(whole[0].measured["min_ratio"], rel=1e-6, abs=1e-12)
    assert abs(math.sin(qw[3])) < 1e-6
    rows0 = [g for g in cx if g.measured.get("feature") == 0]
    assert len(rows0) == 1 and rows0[0].severity == "info"
    q0 = np.array(rows0[0].witness["q"])
    s0 = np.linalg.svd(_planar_jac(model, q0, 2), compute_uv=False)
    assert s0[-1] / s0[0] == pytest.approx(rows0[0].measured["min_ratio"], rel=1e-6)
    # det_B per feature point: det(I - A_i) of the block of Eq. (52) at the witness
    for g in rep.by_condition("det_B"):
        i = g.measured["feature"]
        A = np.array(model["desired"](g.witness["x"], g.witness["t"])[2])
        blk = slice(2 * i, 2 * i + 2)
        assert np.linalg.det(np.eye(2) - A[blk, blk]) == pytest.approx(g.measured["det_B"],
                                                                       abs=1e-9)
    # B.6 with two points: w_1 > 0 where the r-feedback of feature 0's regions acts
    b6 = [g for g in rep.by_condition("weight_region") if "B.6" in g.message]
    assert b6[0].severity == "violation" and b6[0].measured["features"] == [1]
