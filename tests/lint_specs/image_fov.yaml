# A lint spec for tests/test_lint.py: the limited field of view of Sec. 5.2 (r = p, Cartesian;
# x = the image of the tip through a camera looking down on the arm), with the paper's image
# regions, task region, trajectory and kappas; the 2-link arm of specs/paper_5_1_singularity.yaml.
# CHOICE camera: affine, 25 V/m along the image's h axis and 28 V/m along v (a PSD camera over
# the plane), offset so that the box centre p_r1 = (-0.42, 0.13) m of Sec. 5.2 images at the
# field-of-view centre (-0.22, 0.55) V.
# The r-regions are matched to the x-regions (Remark 2, kind: matched) with a 5 % margin: the
# Cartesian box of Eq. (15) inside the field of view and the Cartesian region behind the
# occlusion.
# What the lint must find: the paper's task region (x_b = -1.72 / 1.78 V, -1.45 / 2.25 V) reaches
# outside the field of view f_E <= 0 (h from -2.07 to 1.63 V, v from -1.30 to 2.40 V), so the
# controller asks for x-feedback where the camera does not see the tip (task_inside_external).
name: lint_image_fov
robot:
  kind: planar
  gravity: [0.0, 0.0]
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}
task:
  r: {kind: cartesian}
  x:
    kind: image
    camera: {model: affine, scale: [25, 28], rotation: 0, offset: [10.28, -3.09], units: V}
potential: {order: 4}
regions:
  reaching:
    external:
      - kind: matched
        from: regions.desired.external[0]
        margin: 0.05
        k_r: 3.0e-7            # k_rE1 of Sec. 5.2
    internal:
      - kind: matched
        from: regions.desired.internal[0]
        margin: 0.05
        k_r: 1.0e-4            # CHOICE (not printed)
  desired:
    external:
      - center: [-0.22, 0.55]  # x_E1 [V]
        semi_axes: [1.85, 1.85]
        order: 10
        kappa: 0.81
        k_x: 0.01
        weight: {semi_axes: [1.2, 1.2], kappa: 0.8}   # CHOICE
    internal:
      - center: [-0.22, 1.75]  # x_I11 [V]
        semi_axes: [1.12, 0.2]
        order: 2
        kappa: 1.25
        k_x: 1.0               # CHOICE (not printed)
        k_c: 0.05              # CHOICE
        weight: {semi_axes: [2.0, 0.36], kappa: 0.7}  # CHOICE: kappa_w d >= kappa_I b (Eq. 47)
    task: {lower: [-1.72, -1.45], upper: [1.78, 2.25], k_T: 0.1}
trajectory:
  constant: [-0.22, 0.55]
  varying: ["0.7*cos(0.4*t)", "0.7*sin(0.4*t)"]
  period: 2*pi/0.4
controller: {k_p: 1, alpha_x: 1, alpha_r: 1, K_s: [0.0005, 0.0005]}
adaptation: {L_d: [0.001]}
simulation:
  q0: [1.1907262528, 1.0851183663]   # the tip at (-0.10, 0.61) m, outside the field of view
  duration: 10
  rate_hz: 1000
