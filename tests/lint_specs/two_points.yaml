# A lint spec for tests/test_lint.py: several feature points (m = 2, Eqs. 20-27 per point, A of
# Eq. 52 block diagonal). A planar 4-link arm, x = [p1; p2]: p1 the end of link 2, p2 the tip
# (J_x is 4 x 4, det J_x = l1 l2 sin q2 . l3 l4 sin q4); r = q with the joint bands of q2
# matched (Remark 2) to the x-regions of feature 0 (an annulus 0.1 m <= |p1| <= 0.55 m: q2 away
# from 0 and pi). Feature 1 may go anywhere in reach (|p2| <= 1.1 m).
# Seeded defect, in feature 1 only: its task region (lower/upper +-0.45 m about x_d) misses part
# of its reference region |p2| <= 0.88 m (Remark 5(ii)). Real and not seeded: J_x is singular at
# q4 = 0 inside the x-regions (no r-region can cover it: its x-region is not a region of p2).
name: lint_two_points
robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.3, mass: 1.0, com: [0.15, 0.0], inertia: 0.01}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
    - {length: 0.2, mass: 0.5, com: [0.1, 0.0], inertia: 0.005}
task:
  r: {kind: joint}
  x: {kind: cartesian, points: [{link: 2}, {link: 4}]}
potential: {order: 4}
regions:
  reaching:
    external:
      - kind: matched
        from: regions.desired[0].external[0]
        margin: 0.02
        k_r: 100
    internal:
      - kind: matched
        from: regions.desired[0].internal[0]
        margin: 0.02
        k_r: 100
  desired:
    - external:
        - {center: [0, 0], semi_axes: [0.55, 0.55], order: 2, kappa: 0.8, k_x: 10,
           weight: {semi_axes: [0.44, 0.44], kappa: 0.8}}
      internal:
        - {center: [0, 0], semi_axes: [0.1, 0.1], order: 2, kappa: 1.5, k_x: 1000, k_c: 1,
           weight: {semi_axes: [0.25, 0.25], kappa: 0.7}}
      task: {lower: [-0.8, -0.6], upper: [0.6, 0.8], k_T: 1}
    - external:
        - {center: [0, 0], semi_axes: [1.1, 1.1], order: 2, kappa: 0.8, k_x: 10,
           weight: {semi_axes: [0.88, 0.88], kappa: 0.8}}
      task: {lower: [-0.45, -0.05], upper: [0.45, 0.85], k_T: 1}   # LINT: too small
trajectory:
  - {constant: [-0.1, 0.3], varying: ["0.03*cos(0.4*t)", "0.03*sin(0.4*t)"], period: 2*pi/0.4}
  - {constant: [0.0, 0.4], varying: ["0.05*cos(0.4*t)", "0.05*sin(0.4*t)"], period: 2*pi/0.4}
controller: {k_p: 1, alpha_x: 1, alpha_r: 1, K_s: [0.01, 0.01, 0.01, 0.01]}
adaptation: {L_d: [0.01]}
simulation:
  q0: [0.5, 1.0, 0.5, 0.5]
  duration: 10
  rate_hz: 1000
