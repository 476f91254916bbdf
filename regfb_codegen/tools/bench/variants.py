"""The specs of the scaling table beyond the committed ones (a 3-DOF arm, a planar 8-link arm with
1, 2 and 4 image feature points) and the comparison of dynamics formulations, for
``regfb bench --scaling``."""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["SPECS_DIR", "PLANAR8_POINTS", "PLANAR8_CAMERA", "read_yaml", "elbow_3dof",
           "planar8_image", "planar8_lagrangian", "formulation_comparison", "scaling_variants"]

#: The committed specs the scaling variants are built from (repository files, like the NumPy
#: reference: absent from an installed wheel).
SPECS_DIR = Path(__file__).resolve().parents[3] / "specs"

#: Feature points of the planar 8-link variants: the links carrying a point, per m.
PLANAR8_POINTS: dict[int, tuple[int, ...]] = {1: (8,), 2: (4, 8), 4: (2, 4, 6, 8)}

#: The camera of the planar 8-link variants: a pinhole 1 m above the base looking straight
#: down (camera x = world x, camera y = -world y), 500 px per metre in the robot plane.
PLANAR8_CAMERA: dict[str, Any] = {
    "model": "pinhole", "focal": [500.0, 500.0], "principal": [320.0, 240.0],
    "position": [0.0, 0.0, 1.0], "rpy": ["pi", 0.0, 0.0], "units": "px"}


def read_yaml(path: Path) -> dict[str, Any]:
    """The YAML document of ``path``."""
    import yaml

    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def elbow_3dof(dh6: dict[str, Any]) -> dict[str, Any]:
    """The first three links of the UR5-like spec (base yaw, shoulder, elbow): x = the 3-D
    position of the frame-3 origin (J_x is 3 x 3, J_x^+ = J_x^-1 where it exists), r = q with
    the elbow band q3 ~ 0 (external) and the shoulder singularity (the point on the axis of
    joint 1: -a2 cos q2 - a3 cos(q2 + q3) = 0 without the wrist offset), everything else (regions
    in x, trajectory, gains of the first three joints, plant) as in the 6-DOF spec."""
    d = copy.deepcopy(dh6)
    d["name"] = "bench_dh_3dof_elbow"
    d["description"] = "regfb bench scaling variant: the first 3 links of dh_6dof_cartesian"
    d["codegen"] = {"prefix": "bench_dh3"}
    d["robot"]["links"] = d["robot"]["links"][:3]
    d["simulation"]["plant"] = d["simulation"]["plant"][:3]
    for key in ("q0", "qd0"):
        d["simulation"][key] = d["simulation"][key][:3]
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = d["controller"]["K_s"][:3]
    reach = d["regions"]["reaching"]
    reach["external"] = [r for r in reach["external"] if r.get("joint", 0) <= 3]
    reach["internal"] = [{"kind": "expression", "k_r": 1.0e7,
                          "expression": "(-0.425*cos(q2) - 0.39225*cos(q2 + q3))**2 - 0.08**2"}]
    return d


def planar8_image(p51: dict[str, Any], m: int) -> dict[str, Any]:
    """An 8-link planar arm as a DH chain (alpha = 0, the 5.1 arm's reach 0.7218 m in 8 equal
    links, 2.4 kg in all, the plant 20 % heavier), x = the images of ``m`` feature points (the
    ends of the links :data:`PLANAR8_POINTS`) through :data:`PLANAR8_CAMERA`, so dim x = 2 m <= 8
    = n as J_x^+ = J_x' (J_x J_x')^-1 needs. Each point gets the 5.1 regions and trajectory
    scaled by its link's reach (k/8) and mapped into the image (u = 500 X + 320,
    v = -500 Y + 240 px); r = q with the 5.1 joint bands on joint 2. A code-size variant, not a
    tuned experiment."""
    d = copy.deepcopy(p51)
    n = 8
    length = 0.7218 / n
    mass = 2.4 / n
    d["name"] = f"bench_planar8_image_m{m}"
    d["description"] = f"regfb bench scaling variant: 8-link planar DH arm, {m} image points"
    d["codegen"] = {"prefix": f"bench_p8m{m}"}
    rod = [1e-5, mass * length**2 / 12, mass * length**2 / 12, 0.0, 0.0, 0.0]
    d["robot"] = {"kind": "dh", "gravity": [0.0, 0.0, 0.0],
                  "links": [{"a": length, "alpha": 0.0, "d": 0.0, "mass": mass,
                             "com": [length / 2, 0.0, 0.0], "inertia": rod} for _ in range(n)]}
    d["simulation"]["plant"] = [{"mass": 1.2 * mass, "com": [0.55 * length, 0.0, 0.0],
                                 "inertia": [1.2 * v for v in rod]} for _ in range(n)]
    d["simulation"]["q0"] = [1.6] + [0.2] * (n - 1)
    d["simulation"]["qd0"] = [0.0] * n
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = [0.01] * n
    f, (cu, cv) = 500.0, PLANAR8_CAMERA["principal"]

    def point(xy: Sequence[float], s: float) -> list[float]:
        return [f * s * xy[0] + cu, -f * s * xy[1] + cv]

    desired, trajectories = [], []
    ref, tr = p51["regions"]["desired"], p51["trajectory"]
    for link in PLANAR8_POINTS[m]:
        s = link / n
        e = copy.deepcopy(ref)
        for region in [*e["external"], *e["internal"]]:
            region["center"] = point(region["center"], s)
            region["semi_axes"] = [f * s * a for a in region["semi_axes"]]
            region["weight"]["semi_axes"] = [f * s * a for a in region["weight"]["semi_axes"]]
        lo, up = e["task"]["lower"], e["task"]["upper"]
        e["task"]["lower"] = [f * s * lo[0] + cu, -f * s * up[1] + cv]
        e["task"]["upper"] = [f * s * up[0] + cu, -f * s * lo[1] + cv]
        desired.append(e)
        vx, vy = tr["varying"]
        trajectories.append({"constant": point(tr["constant"], s),
                             "varying": [f"{f * s}*({vx})", f"{-f * s}*({vy})"],
                             "period": tr["period"]})
    x: dict[str, Any] = {"kind": "image", "camera": dict(PLANAR8_CAMERA)}
    if m == 1:
        x["link"] = PLANAR8_POINTS[m][0]
        d["regions"]["desired"], d["trajectory"] = desired[0], trajectories[0]
    else:
        x["points"] = [{"link": k} for k in PLANAR8_POINTS[m]]
        d["regions"]["desired"], d["trajectory"] = desired, trajectories
    d["task"] = {"r": {"kind": "joint"}, "x": x}
    return d


def planar8_lagrangian(p51: dict[str, Any]) -> dict[str, Any]:
    """The 8-link arm of :func:`planar8_image` as ``robot.kind: planar`` (Lagrangian dynamics,
    x = the Cartesian tip with the 5.1 regions and trajectory unscaled): the formulation
    comparison of :func:`formulation_comparison`."""
    d = copy.deepcopy(p51)
    n = 8
    length, mass = 0.7218 / n, 2.4 / n
    d["name"] = "bench_planar8_lagrangian"
    d["codegen"] = {"prefix": "bench_p8l"}
    d["robot"]["links"] = [{"length": length, "mass": mass, "com": [length / 2, 0.0],
                            "inertia": mass * length**2 / 12} for _ in range(n)]
    d["simulation"]["plant"] = [{"mass": 1.2 * mass, "com": [0.55 * length, 0.0],
                                 "inertia": 1.2 * mass * length**2 / 12} for _ in range(n)]
    d["simulation"]["q0"] = [1.6] + [0.2] * (n - 1)
    d["simulation"]["qd0"] = [0.0] * n
    d["simulation"].pop("checks", None)
    d["controller"]["K_s"] = [0.01] * n
    return d


def formulation_comparison() -> list[dict[str, Any]]:
    """CasADi operation counts of the same robot with different dynamics formulations (built,
    not compiled): the 6-DOF spec with ``dh_formulation`` ``rnea`` (default) and ``jacobian``
    (M from the link Jacobians, C from the Christoffel symbols by AD), and the 8-link planar arm
    as ``planar`` (symbolic Lagrangian) and as a DH chain (Newton-Euler). Empty when ``specs/``
    is absent."""
    import tempfile as _tempfile

    from regfb_codegen.load import load_spec
    from regfb_codegen.model.build import build

    dh6, p51 = SPECS_DIR / "dh_6dof_cartesian.yaml", SPECS_DIR / "paper_5_1_singularity.yaml"
    if not (dh6.is_file() and p51.is_file()):
        return []
    rows = []

    def row(what: str, model: Any, seconds: float) -> dict[str, Any]:
        F = model.functions
        return {"robot": what, "n": model.n, "p": model.p, "build_s": seconds,
                **{f"{k}_operations": int(F[k].n_instructions())
                   for k in ("controller", "plant", "regressor")}}

    for formulation in ("rnea", "jacobian"):
        t0 = time.perf_counter()
        model = build(load_spec(dh6), dh_formulation=formulation)
        rows.append(row(f"dh_6dof_cartesian, {formulation}", model, time.perf_counter() - t0))
    import yaml

    with _tempfile.TemporaryDirectory(prefix="regfb-bench-formulations-") as tmp:
        for kind, doc in (("planar (Lagrangian)", planar8_lagrangian(read_yaml(p51))),
                          ("dh (Newton-Euler), image x", planar8_image(read_yaml(p51), 1))):
            path = Path(tmp) / f"{doc['name']}.yaml"
            path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
            t0 = time.perf_counter()
            model = build(load_spec(path))
            rows.append(row(f"8-link planar arm, {kind}", model, time.perf_counter() - t0))
    return rows


def scaling_variants(out_dir: str | os.PathLike[str]) -> list[Path]:
    """The specs of the scaling table beyond the ones benchmarked: a 3-DOF arm, the committed
    ``specs/elbow_3dof_singularity.yaml`` when it exists, else :func:`elbow_3dof` written into
    ``out_dir``; and the planar 8-link arm with 1, 2 and 4 image feature points
    (:func:`planar8_image`) written into ``out_dir``; built from
    ``specs/dh_6dof_cartesian.yaml`` and ``specs/paper_5_1_singularity.yaml``. Returns the paths
    (empty when ``specs/`` is absent)."""
    import yaml

    dh6, p51 = SPECS_DIR / "dh_6dof_cartesian.yaml", SPECS_DIR / "paper_5_1_singularity.yaml"
    if not (dh6.is_file() and p51.is_file()):
        return []
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    elbow = SPECS_DIR / "elbow_3dof_singularity.yaml"
    paths = [elbow] if elbow.is_file() else []
    docs = [] if paths else [elbow_3dof(read_yaml(dh6))]
    docs += [planar8_image(read_yaml(p51), m) for m in sorted(PLANAR8_POINTS)]
    for d in docs:
        path = out / f"{d['name']}.yaml"
        path.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
        paths.append(path)
    return paths
