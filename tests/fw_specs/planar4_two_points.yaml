# Test spec of the firmware interface for measured task variables (tests/test_firmware_measured.py):
# a 4-link planar arm with two feature points in x (the tips of links 2 and 4, m = 2, nx = 4) and a
# reaching variable r = the image of the tip (a camera of unit scale), so that the firmware inputs carry visible[2] and r_meas,
# with runtime gains (the step calls controller_measured_tunable). Not a tuned controller: the
# regions and gains only have to satisfy the loader's conditions. J_x is square (4 x 4) here, so
# the float build fails the golden vectors near its singular configurations (inf in float where
# double stays finite); the tests run the double build only.
name: planar4_two_points
robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.25, mass: 1.0, com: [0.12, 0.0], inertia: 0.008}
    - {length: 0.25, mass: 0.8, com: [0.12, 0.0], inertia: 0.006}
    - {length: 0.25, mass: 0.6, com: [0.12, 0.0], inertia: 0.004}
    - {length: 0.25, mass: 0.4, com: [0.12, 0.0], inertia: 0.002}
task:
  # r: the tip seen by a camera of unit scale (image = p, so the regions keep their metres): r_meas
  r: {kind: image, camera: {model: affine, scale: [1, 1], units: m}}
  x:
    kind: cartesian
    points: [{link: 2}, {link: 4}]
potential:
  order: 4
regions:
  reaching:
    external:
      # r-feedback where the tip is far out: h = |p|^2 - 0.8^2 >= 0
      - kind: expression
        expression: "r1**2 + r2**2 - 0.64"
        k_r: 50
  desired:
    - external:
        - center: [0.0, 0.0]
          semi_axes: [0.6, 0.6]
          order: 2
          kappa: 0.9
          k_x: 20
          weight: {semi_axes: [0.5, 0.5], kappa: 0.8}
      task: {lower: [-0.6, -0.6], upper: [0.6, 0.6], k_T: 5}
    - external:
        - center: [0.0, 0.0]
          semi_axes: [1.1, 1.1]
          order: 2
          kappa: 0.9
          k_x: 20
          weight: {semi_axes: [0.95, 0.95], kappa: 0.8}
      task: {lower: [-1.1, -1.1], upper: [1.1, 1.1], k_T: 5}
trajectory:
  - {constant: [0.3, 0.2], varying: ["0.02*cos(t)", "0.02*sin(t)"], period: 2*pi}
  - {constant: [0.5, 0.4], varying: ["0.05*cos(t)", "0.05*sin(t)"], period: 2*pi}
controller:
  k_p: 1
  alpha_x: 1
  alpha_r: 1
  K_s: [0.5, 0.5, 0.5, 0.5]
adaptation:
  L_d: [0.01]
simulation:
  q0: [0.3, 0.4, 0.3, 0.2]
  duration: 1
  rate_hz: 1000
codegen:
  prefix: regfb_p4m
  gains: runtime
