# Li & Cheah, regional feedback control, Sec. 5.1 on the realistic plant of
# specs/paper_5_1_realistic.yaml (joint friction, rotor inertia, 20 N m torque limits, 2^17-count
# encoders with the velocity from differences, one sample of delay, the model 20 % off in mass,
# MuJoCo as the plant), with the gains PRINTED in the paper, unscaled, as in
# tests/tune_specs/paper_5_1_printed.yaml: k_p = 1, alpha_x = alpha_r = 1, K_s = 0.0005,
# L_d = 0.001, k_rE1 = k_rI11 = 100, k_xE1 = 6000, k_xI11 = 200000, k_c11 = 20, k_T1 = 60.
# The robot, plant, sensing, engine and region geometry are those of
# specs/paper_5_1_realistic.yaml (see the reasons there: the wider r-band b_E1 = pi/4 and
# kappa_E1 = 0.67 are geometry, not gains). The start of `regfb tune` on the realistic plant in
# the README ("Gain tuning, measured"). Measured in MuJoCo over 60 s: 0.527 mm over the last period
# on this plant, 0.449 mm with the model's links x1.3, 101.7 mm with x0.7 (at the torque limit for
# 23.6 % of the samples).
name: paper_5_1_realistic_printed
description: >
  2-link SCARA of Sec. 5.1 with joint friction, armature, torque limits, 2^17-count encoders and one
  sample of delay, MuJoCo as the plant: leaves the singular configuration on joint-space feedback
  and tracks the Cartesian circle of Sec. 5.1.

robot:
  kind: planar
  gravity: [0.0, 0.0]          # horizontal plane: gravity acts along the joint axes
  # CHOICE torque limits 20 N m per joint: a small geared servo; the run stays below 1.3 N m.
  torque_limits: [20.0, 20.0]
  # CHOICE the model's joints: the nominal friction and armature of the drive's data sheet
  # (theta_hat(0) = these values, adapted by Eq. (55) like the inertial parameters).
  # CHOICE coulomb_smoothing v_s = 0.01 rad/s: the model's tanh(q_r-dot / v_s) is within 1 % of
  # sign(q_r-dot) above 0.027 rad/s, so the compensation matches the plant's exact sign except
  # at velocity reversals (with 0.05 rad/s it covers only 0.27 of the 0.3 N m at 0.08 rad/s).
  joints:
    - {viscous: 0.1, coulomb: 0.3, coulomb_smoothing: 0.01, armature: 0.02}
    - {viscous: 0.1, coulomb: 0.3, coulomb_smoothing: 0.01, armature: 0.02}
  # Links as paper_5_1_singularity.yaml (l1 = l2 = 0.3609 m: see the reasons there).
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}

task:
  r: {kind: joint}             # Eq. (6): r = q, J_r = I
  x: {kind: cartesian}         # Eq. (5): x = p, the tip of link 2

potential:
  # N = 4 as printed. (N = 2 also converges, 0.61 mm, but its potentials are only C^1: the Hessian
  # in q_r-ddot (Eqs. 54-55), hence tau, jumps at every region boundary, 0.077 N m across the r-band
  # edge, and the float build's golden-vector check fails on boundary states: 3.0e-2 > 2e-3.)
  order: 4

regions:
  reaching:                    # regions in r = q, Eqs. (7)-(8), (28)-(29)
    external:
      # Eq. (7): h_E1 = b_E1^2 - q2^2 >= 0 around the singular configuration q2 = 0.
      - kind: joint
        joint: 2
        center: 0
        # CHOICE b_E1 = pi/4 (paper pi/15): the reach at q2 = b_E1 is 0.667 m, so the r-region
        # overlaps the x-region f_E1 <= 0 for q2 in [0.206, 0.785] rad (pi/15: [0.206, 0.209]); with
        # N = 4 both potentials vanish cubically at their boundaries, so the hand-over must happen
        # where both still pull: at q2 = 0.7 rad f_E1 = -0.107 (pi/15: -0.0005 at the r-edge).
        half_width: pi/4       # b_E1
        k_r: 151.0               # tuned by regfb tune (was 100); k_rE1 as printed
    internal:
      # Eq. (8): h_I11 = (q2 - pi)^2 - b_I11^2 <= 0 around q2 = pi.
      # CHOICE k_rI11 = k_rE1 (not printed).
      - kind: joint
        joint: 2
        center: pi
        half_width: pi/10      # b_I11
        k_r: 274.1  # tuned by regfb tune (was 100)
  desired:                     # regions in x = p, Eqs. (24)-(27), (34)-(39)
    external:
      - center: [0.0, 0.0]     # p_E1
        semi_axes: [0.718, 0.718]   # a_11 = a_12
        order: 2               # n_E1
        # CHOICE kappa_E1 = 0.67 (paper 0.65): the reference region kappa a = 0.481 m then holds the
        # printed circle (|p_d| <= 0.4734 m), as Eq. (47) asks; with 0.65 the stiffer P_E pushes the
        # arm inwards where the circle leaves 0.4667 m (N = 2: 3.6 mm over the last period).
        kappa: 0.67            # kappa_E1
        k_x: 1537.0              # tuned by regfb tune (was 6000); k_xE1 as printed
        # CHOICE weight region as paper_5_1_singularity.yaml (c = 0.6 m, kappa_w1 = 0.8, outside
        # the reference region; see the reasons there).
        weight: {semi_axes: [0.6, 0.6], kappa: 0.8, beyond_reference_region: true}
    internal:
      - center: [0.0, 0.0]     # p_I11
        semi_axes: [0.112, 0.112]   # b_111 = b_112
        order: 2               # n_I11
        kappa: 1.5             # kappa_I11
        k_x: 1.301e+04            # tuned by regfb tune (was 200000); k_xI11 as printed
        # CHOICE k_c11 = 20 (= k_T1/3 > k_T1/N), as tests/tune_specs/paper_5_1_printed.yaml.
        k_c: 59.92  # tuned by regfb tune (was 20)
        # CHOICE weight region as paper_5_1_singularity.yaml (d = 0.25 m, kappa_w11 = 0.7).
        weight: {semi_axes: [0.25, 0.25], kappa: 0.7}
    task:                      # Eq. (27): absolute boundary positions per side
      lower: [-0.51, -0.51]    # p_b1k where p_1k <= p_d1k
      upper: [0.51, 0.51]      # p_b1k where p_1k >  p_d1k
      k_T: 16.57                  # tuned by regfb tune (was 60); k_T1 as printed

trajectory:                    # Eqs. (48)-(49): p_d = p_c + w(p) p_v(t)
  constant: [-0.35, 0.13]
  varying: ["0.1*cos(0.4*t - pi/2)", "0.1*sin(0.4*t - pi/2)"]
  period: 2*pi/0.4

controller:                    # Eqs. (53)-(54)
  k_p: 1.526                       # tuned by regfb tune (was 1); as printed
  alpha_x: 4.621  # tuned by regfb tune (was 1)
  alpha_r: 0.1391  # tuned by regfb tune (was 1)
  K_s: [0.0002911, 0.0002911]        # tuned by regfb tune (was 0.0005, 0.0005); as printed

adaptation:                    # Eq. (55)
  # CHOICE theta_d: the base parameters of the planar chain with the armature merged and one
  # viscous and one Coulomb column per joint (docs/theory.md "Friction and armature"); the paper
  # prints L_d with 2 entries, one value is used for all nine.
  L_d: [7.435e-05]                 # tuned by regfb tune (was 0.001); as printed
  theta0: nominal              # theta_hat(0) from the robot section: the model's mass and friction

simulation:
  # CHOICE true plant: links 20 % heavier than the model (as 5.1); per joint viscous 0.1 N m s/rad,
  # Coulomb 0.3 N m with the exact sign (no smoothing) and rotor inertia 0.02 kg m^2 (= the model's).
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
  # first-order filter, one sample (1 ms) of delay.
  sensing: {encoder_counts: 131072, velocity_filter_hz: 100, delay_samples: 1}
  # q(0) puts the tip at (-0.05, 0.72) m with q2 > 0 (elbow left), q2 = 0.02704 rad.
  q0: [1.6266085, 0.0270418]
  qd0: [0.0, 0.0]
  duration: 60
  checks:                      # regfb simulate exits 1 if a bound is exceeded
    tracking_error_max_last_period: 1.0e-3   # m, the acceptance target (README)
    torque_max_jump: 1.0                     # N m, as specs/paper_5_1_realistic.yaml
  rate_hz: 1000
  mode: sampled
  backend: c
  rtol: 1.0e-9
  atol: 1.0e-11

codegen:
  prefix: regfb_p51rp

# `regfb lint` findings from the printed 5.1 region geometry (README, "Realistic plant"), as in
# specs/paper_5_1_singularity.yaml: accepted, still printed, so `regfb lint` exits 0.
lint:
  accept:
    - condition: task_region
      where: feature 0
      reason: the printed task region (+-0.51 m) misses part of the reference region (Remark 5(ii)); paper's numbers
    - condition: det_B
      where: "*"
      reason: the steep printed weight bands make 1 - dw/dx' u < 0 (README, Known limits (i))
    - condition: weight_region
      where: external weight region of feature 0
      reason: the weight band reaches beyond the reference region (beyond_reference_region)
    - condition: equilibrium
      where: unstable*
      reason: the tops of P_R at q2 = 0 and q2 = pi (Eqs. 7-8) attract no motion
    - condition: plateau
      where: "*"
      reason: N = 4 (as printed) gives P_R and P_E zero slope at their boundaries (README)
