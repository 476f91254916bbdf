# Li & Cheah, regional feedback control, Sec. 5.2 on a realistic plant (README "Realistic plant").
# The field-of-view experiment of specs/paper_5_2_field_of_view.yaml (same arm, start, camera, view,
# occlusion, box and image circle) on a plant with joint friction, rotor inertia, torque limits,
# encoders, one sample of delay and a model 20 % off in mass, simulated in MuJoCo with the generated
# C at 1 kHz. Every value that differs from paper_5_2_field_of_view.yaml is marked CHOICE or SCALED
# with its reason; the numbers quoted are measured (README "Realistic plant, Sec. 5.2").
# Why the shipped 5.2 gains stall on this plant: the arm reaches the view only by being thrown
# (K_s = 0.04, the box potential's force <= 0.8 N at the start and falling as u^7, Eq. (28) with
# N = 4); with 0.3 N m of Coulomb friction it creeps (tau = 0.30 N m, q2 creeps 0.13 rad in 10 s) and
# never sees the view. With a stiff velocity loop the arm follows the flow of P_R, but the speed of
# that flow falls ~150x from the start to the occlusion (h^3 u, Eq. (15)); through the occlusion only
# P_R carries the arm (Eq. (40) is flat inside it). Leaving the occlusion the arm crosses the weight
# band of (A.3), where the matrix I - J_x^+ A J_x inverted in Eq. (53) has det = 1 - dw/dx . u
# (Eqs. 50-51): with the task region's upper side 2.25 V it is negative over most of that band
# while x_v points down (the circle's lower half), and a run that leaves the occlusion then
# diverges (measured: the earlier gains with the calibrated camera; k_T1 = 2 on regfb's plant
# without sensor effects, the generated example loop's). The
# upper side 1.5 V keeps it >= 0.42 where the arm leaves the occlusion for every phase (below).
# The camera is the model's (calibrated): the paper takes J_x as known (simulation.sensors below).
name: paper_5_2_realistic
description: >
  Sec. 5.2 with joint friction, armature, torque limits, 2^17-count encoders and one sample of
  delay, MuJoCo as the plant: the 2-link SCARA starts outside the PSD camera's field of view at
  (-0.10, 0.61) m, reaches it on Cartesian feedback (box region of Eq. 15), passing an occluded area of the image on Cartesian
  feedback and tracking the image circle of Sec. 5.2.

robot:
  kind: planar
  gravity: [0.0, 0.0]
  # CHOICE torque limits 20 N m per joint, as specs/paper_5_1_realistic.yaml.
  torque_limits: [20.0, 20.0]
  # CHOICE the model's joints as specs/paper_5_1_realistic.yaml: the drive's nominal friction and
  # armature (theta_hat(0), adapted by Eq. (55)); v_s = 0.005 rad/s in the model's
  # tanh(q_r-dot / v_s) (paper_5_1_realistic.yaml: 0.01): joint 1 reverses slowly on the circle,
  # and while |q_r-dot_1| < ~2 v_s the model's friction falls short of the plant's 0.3 N m and the
  # joint sticks (README "Realistic plant, Sec. 5.2").
  joints:
    - {viscous: 0.1, coulomb: 0.3, coulomb_smoothing: 0.005, armature: 0.02}
    - {viscous: 0.1, coulomb: 0.3, coulomb_smoothing: 0.005, armature: 0.02}
  # CHOICE the robot and plant of specs/paper_5_1_singularity.yaml (the same SCARA): l = 0.3609 m.
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}

task:
  r: {kind: cartesian}         # Eq. (14): r = p, the tip of link 2
  x:                           # Eq. (13): x = x_I, the image of the tip
    kind: image
    # CHOICE camera (the paper gives none): an affine camera looking down on the robot plane,
    # x = s Rot(rotation) p + offset, s = 5 V/m, the offset chosen so that the box centre
    # p_r1 = (-0.42, 0.13) m images to the field-of-view centre x_E1 = (-0.22, 0.55) V.
    # With the rotation below: the start (-0.10, 0.61) m images to (1.77, 2.64) V, f_E1 = 4.4 > 0:
    # outside the view; the image circle (radius 0.7 V) is a circle of radius 0.14 m around p_r1;
    # the occlusion centre (-0.22, 1.75) V is the point (-0.462, 0.366) m, across the way from
    # the start down to the box.
    # CHOICE rotation = -pi/18 (paper_5_2_field_of_view.yaml: +pi/18; image axes 10 deg from the
    # robot's x/y the other way). With friction the arm follows the flow of P_R (Eq. 28) instead
    # of coasting; at +pi/18 that flow crosses the occlusion in its middle (image x = -0.1 V),
    # where P_T (Eq. 39) falls most across it, and the arm creeps 16 s through it and is kicked
    # out of the exit band (18 saturated samples at k_T1 = 1); at -pi/18 it crosses near the
    # occlusion's right part (enters at x = (0.65, 1.88) V, leaves at (0.32, 1.57) V), where P_T
    # falls less across it: 4.0 s inside, no sample saturated. rotation 0: the arm chatters
    # after the occlusion (34,949 saturated samples).
    camera:
      model: affine
      scale: [5.0, 5.0]
      rotation: -pi/18
      offset: ["-0.22 - 5*(cos(-pi/18)*(-0.42) - sin(-pi/18)*0.13)", "0.55 - 5*(sin(-pi/18)*(-0.42) + cos(-pi/18)*0.13)"]
      units: V

potential:
  order: 4                     # CHOICE N = 4: printed for Sec. 5.1 only

regions:
  reaching:                    # regions in r = p
    external:
      # Eq. (15): the per-axis box, r-feedback where h_E1,k >= 0, i.e. outside the box.
      - kind: box
        center: [-0.42, 0.13]  # p_r1
        lower: [-0.48, 0.06]   # p_b1k where p_1k <= p_r1k
        upper: [-0.36, 0.19]   # p_b1k where p_1k >  p_r1k
        # SCALED k_rE1 = 2e-7 (paper 3e-7; paper_5_2_field_of_view.yaml 1e-9). With friction only the
        # flow of P_R carries the arm to the view and through the occlusion (P_D of Eq. (40) is flat
        # inside it), and that flow, 2 k_rE1 h^3 u / (p_b - p_r) per axis with N = 4, falls ~150x
        # from the start (h_E1,2 = 63) to the occlusion (h ~ 15): with the shipped 5.2 gains (1e-9,
        # K_s = 0.04) the arm creeps (tau = 0.30 N m, the Coulomb friction) and is not in the view
        # after 10 s; 3e-9 with K_s = 1 neither; 1e-8 (K_s = 1) stalls on the occlusion's
        # reference band (the saddle of Remark 5(iv)); 1e-7 starts at
        # q_r-dot = (0.9, 1.7) rad/s (tau(0) = 4.0 / 7.1 N m); with the flat exit band of P_I
        # below (k_c11 = k_T1/N) it creeps for more than 60 s below the occlusion on the
        # example loop's plant, 2e-7 leaves it at 3.7 s (tau(0) = 7.6 / 14.0 N m; 3e-7: 33
        # samples at 20 N m at the start).
        k_r: 2.0e-7
  desired:                     # regions in x (volts)
    external:
      # Eqs. (22), (34): the field of view f_E1 <= 0.
      - center: [-0.22, 0.55]  # x_E1
        semi_axes: [1.85, 1.85]   # a_11 = a_12
        order: 10              # n_E1
        kappa: 0.81            # kappa_E1
        k_x: 0.01              # k_xE1 as printed
        # CHOICE weight region (A.2): c = 1.05 V, kappa_w1 = 0.8 (paper_5_2_field_of_view.yaml:
        # 1.2 V, 0.7): w_E = 1 within 0.84 V of x_E1 as there (the circle has radius 0.7 V), and
        # c <= kappa_E1 a = 1.4985 V (Eq. 47). c is smaller so that w = 0 wherever J_x is
        # singular, as the regional feedback of Remark 6 needs: with the camera turned by -pi/18
        # the stretched arm (q2 = 0, |p| = 0.7218 m) passes within 1.0987 V of x_E1 in the
        # order-10 norm of the view, inside c = 1.2 V, beside the occlusion where w_I > 0
        # (w up to 0.065 there, J_x^+ of Eq. (53) a 0/0); with c = 1.05 V f_w >= 0.57 on the
        # whole stretched arm, so w = 0 there. Measured (earlier gains): the 60 s run unchanged (8.2 mV either).
        weight: {semi_axes: [1.05, 1.05], kappa: 0.8}
    internal:
      # Eqs. (23), (37): the occlusion, x-feedback infeasible where f_I11 < 0.
      - center: [-0.22, 1.75]  # x_I11
        semi_axes: [1.12, 0.2]   # b_111, b_112
        order: 2               # n_I11
        kappa: 1.25            # kappa_I11 as printed
        # CHOICE k_xI11 (not printed) = N^2 / (1 - 1/kappa^2)^(N^2): P_I11 = 1 outside its
        # reference region (Eq. 38), so P_D = P_T + P_E there; the printed pair of Sec. 5.1
        # (200000, kappa 1.5) gives 1.02, the same normalisation.
        k_x: 16/(1 - 1/1.25**2)**16
        # CHOICE k_c11 = k_T1 / N = 0.25 as paper_5_2_field_of_view.yaml: P_D inside the
        # occlusion (Eq. 40) is the top of P_T (Eq. 39), so the occlusion is never a well; with
        # the task region's upper side at 1.5 V, P_T is at its top over the whole occlusion and
        # nearly so across the exit band of (38), so the step k_c - P_T there is small (no kick).
        # Measured with the upper side 2.0 V and k_c11 = 0.99 k_T1/N (k_T1 = 2): the exit kick and
        # the band of (A.3) crossed where det(I - J_x^+ A J_x) < 0, 49,811 saturated samples on
        # the example loop's plant.
        k_c: 0.25
        # CHOICE weight region (A.3): d = (2.8, 0.48) V, kappa_w11 = 0.53 as
        # paper_5_2_field_of_view.yaml: kappa_w d = (1.484, 0.254) >= kappa_I b = (1.4, 0.25)
        # (Eq. 47), and the circle stays 0.02 V outside d (its top x_d = (-0.22, 1.25) V), so
        # w = 1 on the whole circle. The w band is 0.23 V wide.
        weight: {semi_axes: [2.8, 0.48], kappa: 0.53}
    task:                      # Eq. (27): absolute boundary positions per side
      lower: [-1.72, -1.45]    # x_b1h, x_b1v where x_1k <= x_d1k
      # CHOICE x_b1v = 1.5 V (paper_5_2_field_of_view.yaml: 2.25 V), 0.25 V above the circle's
      # top, just above the band of (A.3) below the occlusion. The matrix inverted in Eq. (53) has
      # det(I - J_x^+ A J_x) = 1 - dw/dx . u with u_k = x_vk (x_bk - x_k) / (x_bk - x_dk)
      # (Eqs. 50-51): the nearer x_b1v to the band, the smaller u. Where the arm leaves the
      # occlusion (x = 0.1..0.35 V, y = 1.2..1.5 V) its least value over a period of the circle
      # is 0.42 at 1.5 V, -0.03 at 1.6 V, -0.44 at 1.7 V and -3.2 at 2.25 V (with kappa_I11 = 1.5,
      # kappa_w11 = 0.65), so at 2.25 V a run whose arm crosses the band while x_v points
      # down diverges (1.36 V over the last period with the earlier gains, the calibrated camera
      # and MuJoCo). At 1.6 V 9-12 samples at 20 N m where the arm enters the circle.
      upper: [1.78, 1.5]       # where x_1k > x_d1k
      # CHOICE boundary: smooth, width 0.1 V (docs/spec.md; a deviation from Eq. (27), docs/theory.md
      # "Deviations from the paper"): the two sides' boundary distances blended over
      # |x_k - x_dk| < 0.1 V, so the Hessian of P_T (in q_r-ddot) does not jump at x_k = x_dk.
      # Measured (60 s, MuJoCo, earlier gains: k_T1 = 1, x_b1v = 2.25 V, the camera 2-3 % off):
      # per_side (Eq. 27) 10.7 mV, largest per-sample change of tau over the last period
      # 0.211 N m; smooth 8.2 mV, 0.206 N m; the same transient.
      boundary: smooth
      width: 0.1
      # SCALED k_T1 = 1 (paper 0.1): with a stiff velocity loop the arm follows q_r-dot, and the
      # tracking error is set by alpha_x k_T1 against the friction left over where joint 1
      # reverses (the model's tanh(q_r-dot / v_s) against the plant's exact sign). Measured (60 s,
      # MuJoCo, this spec): k_T1 = 1: 2.80 mV, no sample saturated; 2 (k_c11 = 0.5): 2.05 mV,
      # 28 samples at 20 N m where the arm enters the circle (the task region is 0.25 V deep
      # above the circle's top, so P_T is steep there).
      k_T: 1

trajectory:                    # Eqs. (48)-(49): x_d = x_c + w(x) x_v(t)
  constant: [-0.22, 0.55]
  varying: ["0.7*cos(0.4*t)", "0.7*sin(0.4*t)"]
  period: 2*pi/0.4

controller:                    # Eqs. (53)-(54)
  # k_p = 1, alpha_x = 1, alpha_r = 1 as printed (paper_5_2_field_of_view.yaml: k_p = 12, which
  # with K_s = 3 and k_rE1 = 1e-7 puts 20 N m on both motors at the start; measured).
  k_p: 1
  alpha_x: 1
  alpha_r: 1
  # SCALED K_s = 3 N m s/rad (paper 0.0005, paper_5_2_field_of_view.yaml 0.04), as
  # specs/paper_5_1_realistic.yaml: a velocity loop stiffer than the friction, so that the arm
  # follows q_r-dot (Eq. 53) instead of being thrown; K_s = 6 with k_p = 3: 9.5 mV but
  # 7 saturated samples at the occlusion's exit.
  K_s: [3.0, 3.0]

adaptation:                    # Eq. (55)
  # CHOICE theta_d: the base parameters of the planar chain with the armature merged and one
  # viscous and one Coulomb column per joint (docs/theory.md "Friction and armature").
  # SCALED L_d = 0.001 for the five inertial parameters (as printed) and 1 for the four friction
  # parameters (viscous1, viscous2, coulomb1, coulomb2; theta_d order of the generated header);
  # Measured with the earlier gains (k_T1 = 1, x_b1v = 2.25 V, the camera 2-3 % off) and L_d = 10
  # on the friction (as specs/paper_5_1_realistic.yaml): 9.7 mV, 6 saturated samples at the occlusion's exit; with a plant of 3x the friction 11.6 mV,
  # none saturated, where L_d = 1 diverges (README "Realistic plant, Sec. 5.2"). In earlier
  # tuning runs (k_rE1 = 1e-7, K_s = 2, kappa_I11 = 1.25) L_d = 10 drove a Coulomb estimate to
  # -0.35 N m within 2 s and diverged at the occlusion's exit.
  L_d: [0.001, 0.001, 0.001, 0.001, 0.001, 1, 1, 1, 1]
  theta0: nominal              # theta_hat(0) from the robot section (the plant is 20 % off)

simulation:
  # CHOICE true plant: links 20 % heavier than the model (as 5.1); per joint viscous 0.1 N m s/rad,
  # Coulomb 0.3 N m with the exact sign (no smoothing) and rotor inertia 0.02 kg m^2, as
  # specs/paper_5_1_realistic.yaml.
  plant:
    links:
      - {mass: 1.92, com: [0.19, 0.0], inertia: 0.024}
      - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}
    joints:
      - {viscous: 0.1, coulomb: 0.3, armature: 0.02}
      - {viscous: 0.1, coulomb: 0.3, armature: 0.02}
  # CHOICE MuJoCo as the plant (RK4 at regfb's sub-step), an engine regfb did not write.
  engine: mujoco
  # CHOICE joint sensing: 2^17 counts/rev encoders, velocity from differences through a 100 Hz
  # first-order filter, one sample (1 ms) of delay (as specs/paper_5_1_realistic.yaml). The camera
  # below is read without delay.
  sensing: {encoder_counts: 131072, velocity_filter_hz: 100, delay_samples: 1}
  # q(0) puts the tip at (-0.10, 0.61) m, elbow left (q2 > 0), as in Sec. 5.1.
  q0: [1.190726252837246, 1.085118366349708]
  qd0: [0.0, 0.0]
  duration: 60
  sensors:
    x:
      # CHOICE the camera is the model's (calibrated): Li and Cheah (Sec. 2, Eq. (3)) take
      # x-dot = J_x(q) q-dot with J_x known and adapt only the dynamics (Eq. 55), so a camera
      # calibration error is outside the paper's assumptions. Measured with the true camera of
      # paper_5_2_field_of_view.yaml (scale +2.5 % / -2 %, rotation +0.01 rad, offset
      # (+0.02, -0.015) V): 7.8 mV, 26 samples at 20 N m where the arm enters the circle's weight
      # band (README "Realistic plant, Sec. 5.2", robustness table). Visibility: the spec's field
      # of view and occlusion on the image (the defaults). White noise 1 mV on each coordinate.
      noise: 0.001
      seed: 1
  checks:                      # regfb simulate exits 1 if a bound is exceeded
    # the 5 mV target (1 mm at 5 V/m) of paper_5_2_field_of_view.yaml; measured 2.80 mV (MuJoCo,
    # 60 s, README "Realistic plant, Sec. 5.2")
    tracking_error_max_last_period: 0.005   # V
    # measured 3.40 N m where the arm comes onto the circle (peak |tau| 14.0 N m at the start, limit
    # 20 N m, none saturated; README robustness table: three plant variants exceed it)
    torque_max_jump: 5.0                    # N m
  rate_hz: 1000
  mode: sampled
  backend: c

codegen:
  prefix: regfb_p52r

# `regfb lint` findings of the paper's Sec. 5.2 geometry (README "Realistic plant, Sec. 5.2"), the
# kinds of specs/paper_5_2_field_of_view.yaml: accepted, still printed, so `regfb lint` exits 0.
lint:
  accept:
    - condition: task_inside_external
      where: feature 0
      reason: the task region reaches beyond the printed view; the visibility flag cuts x-feedback there
    - condition: task_region
      where: feature 0
      reason: an elliptic task region cannot hold the reference region inside the order-10 view unless kappa_E <= 0.758
    - condition: weight_region
      where: B.6
      reason: at 5 V/m the image circle lies outside the box, so the r-feedback never switches off where w > 0
    - condition: det_B
      where: "*"
      reason: the circle passes within 0.25 V of the occlusion, so the weight bands are steep; where the arm leaves the occlusion det_B >= 0.42 at every phase (x_b1v = 1.5 V), the band falls below 0 only at its ends and the view's where the arm does not pass (det_B 1 to 1.64 along the run)
    - condition: conditioning_x
      where: "*"
      reason: r = p has no region around q2 = 0, pi, so J_x is singular at the edge of reach inside the view (w = 0 there)
    - condition: conditioning_r
      where: "*"
      reason: r = p has no region around q2 = 0, pi, so J_r is singular at the edge of reach
    - condition: equilibrium
      where: singular*
      reason: equilibria absorbed by the singular J_r at the stretched arm (no region around q2 = 0), Hessians with negative eigenvalues
    - condition: equilibrium
      where: unstable*
      reason: unstable equilibria at the stretched arm attract no motion
