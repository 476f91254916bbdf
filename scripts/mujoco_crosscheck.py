"""The long MuJoCo cross-check of README "MuJoCo": regfb's sampled run vs MuJoCo as the plant.

For each spec: the generated C controller in closed loop with regfb's plant (RK4, 4 sub-steps
per 1 kHz period, the C sampled loop) and with MuJoCo (regfb_codegen.run.mujoco_engine) with
RK4 at the same step, then at half the step and with the implicitfast integrator, over 60 s;
prints the largest joint-angle difference (rad) and when it occurred.

    python scripts/mujoco_crosscheck.py [--duration 60] [SPEC ...]   (default: the five specs)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from regfb_codegen.load import load_spec
from regfb_codegen.model.build import build
from regfb_codegen.run.mujoco_engine import simulate_mujoco
from regfb_codegen.run.simulation import simulate

SPECS = ("specs/paper_5_1_singularity.yaml", "specs/paper_5_2_field_of_view.yaml",
         "specs/elbow_3dof_singularity.yaml", "specs/micromanipulation.yaml",
         "specs/dh_6dof_cartesian.yaml")
VARIANTS = (("RK4", 4), ("RK4", 8), ("implicitfast", 4))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("specs", nargs="*", default=list(SPECS))
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    for path in args.specs:
        model = build(load_spec(path))
        t0 = time.perf_counter()
        ref = simulate(model, backend="c", mode="sampled", duration=args.duration, substeps=4)
        print(f"{model.spec.name}: regfb sampled run {time.perf_counter() - t0:.1f} s, "
              f"tracking error last period {ref.metrics['tracking_error_max_last_period']:.6e}")
        for integrator, substeps in VARIANTS:
            t0 = time.perf_counter()
            run = simulate_mujoco(model, duration=args.duration, substeps=substeps,
                                  integrator=integrator)
            wall = time.perf_counter() - t0
            dq = np.abs(run.q - ref.q).max(axis=1)
            dqd = np.abs(run.qd - ref.qd).max()
            dth = np.abs(run.theta_hat - ref.theta_hat).max()
            k = int(np.argmax(dq))
            print(f"  MuJoCo {integrator} x{substeps}: max |dq| {dq.max():.3e} rad at t = "
                  f"{run.t[k]:.3f} s, max |dqd| {dqd:.3e} rad/s, max |dtheta_hat| {dth:.3e}, "
                  f"tracking error last period "
                  f"{run.metrics['tracking_error_max_last_period']:.6e} ({wall:.1f} s)")


if __name__ == "__main__":
    main()
