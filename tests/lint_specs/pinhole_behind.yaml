# A lint spec for tests/test_lint.py: x = the image of the tip through a pinhole camera that
# looks along +x, tilted 30 degrees down (optical axis (cos 30, 0, -sin 30)), 0.25 m above the
# plane at (0.3, 0, 0.25) m. Points of the plane with p_x < 0.156 m are behind it (depth
# Z = 0.866 (p_x - 0.3) + 0.125 < 0), and a pinhole camera images them too, mirrored, on the far
# side of the horizon (u > 609 px). Seeded defect: the external x-region (semi-axes 600 x 300 px
# around the principal point) reaches past the horizon and contains such mirrored images, so
# x-feedback acts for points behind the camera (camera_depth).
name: lint_pinhole_behind
robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}
task:
  r: {kind: joint}
  x:
    kind: image
    camera: {model: pinhole, focal: [500, 500], principal: [320, 240], position: [0.3, 0.0, 0.25],
             rpy: [pi, -pi/3, 0]}
potential: {order: 4}
regions:
  reaching:
    external:
      - {kind: joint, joint: 2, center: 0, half_width: pi/15, k_r: 20000}
    internal:
      - {kind: joint, joint: 2, center: pi, half_width: pi/10, k_r: 20000}
  desired:
    external:
      - center: [320, 240]
        semi_axes: [600, 300]
        order: 4
        kappa: 0.7
        k_x: 1.0
        weight: {semi_axes: [300, 200], kappa: 0.8}
    task: {lower: [-200, -50], upper: [800, 530], k_T: 1.0}
trajectory:
  constant: [320, 240]
  varying: ["50*cos(0.4*t)", "50*sin(0.4*t)"]
  period: 2*pi/0.4
controller: {k_p: 0.1, alpha_x: 1, alpha_r: 1, K_s: [0.01, 0.01]}
adaptation: {L_d: [0.01]}
simulation:
  q0: [0.3, 1.0]
  duration: 10
  rate_hz: 1000
