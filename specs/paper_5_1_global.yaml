# Li & Cheah, regional feedback control, Sec. 5.1 with the printed circle changed so that the
# theorem's conditions can hold everywhere (README, "Global convergence, measured"): a variant of
# specs/paper_5_1_singularity.yaml. What changed and why (every other value as there):
# - the circle's radius 0.1 m -> 0.05 m (x_v of Eqs. 48-49, printed 0.1): det(I - J_x^+ A J_x) =
#   1 - dw/dx' u of (53) needs a weight band of (A.3) about 2.1 |u| wide, |u| ~ |x_v| (Eqs. 49-52);
#   between kappa_I b = 0.168 m (Eq. 47) and the printed circle's nearest point 0.273 m there is
#   0.105 m, too little for |x_v| = 0.1 m (det B >= -1.02 at best). The centre (-0.35, 0.13) m
#   is kept, so the circle spans |p| = 0.323..0.423 m, and both bands get room;
# - the weight bands (CHOICES in the printed spec): internal d = 0.31 m, kappa_w = 0.59
#   (w_I = 0 for |p| <= 0.1829 m >= kappa_I b = 0.1803 m with kappa_I11 = 1.61 below, Eq. 47;
#   w_I = 1 from 0.31 m, inside the circle's nearest 0.323 m), external c = 0.65 m, kappa_w = 0.7
#   (w_E = 1 to 0.455 m, beyond the circle's farthest 0.423 m; beyond_reference_region as in the
#   printed spec); regfb lint: det B >= 0.196 (internal band), >= 0.617 (external);
# - k_xI11 200000 -> 40000 and kappa_I11 1.5 -> 1.61 (38): with the printed values T rho(dq_r/dq)
#   reaches 1.95 at T = 1 ms in the band of the internal potential (38) (|p| = 0.112..0.168 m),
#   where the sampled loop blows up (regfb lint, sampled_loop). Outside its reference region
#   (38) equals P_Imax = k_x/N^2 (1/kappa^2 - 1)^(N^2), which multiplies P_T + P_E in (40): the
#   pair keeps P_Imax (1.03 against 1.04) so the rest of the field is unchanged, and widens the
#   band to 0.112..0.180 m; T rho there is then 1.31 at 1 kHz;
# - simulation.rate_hz 1000 -> 3000 (a CHOICE in the printed spec): T rho <= 0.44 < 0.5. In (40)
#   the band's slope is (k_c - P_T - P_E) dP_I/dx, scale-free in the gains, so no gain alone
#   lowers it without weakening the whole field (k_xI11 = 40000 at kappa 1.5, 1 kHz: the spec's own
#   start then coasts 40 s on the flat band and misses its 1 mm check).
name: paper_5_1_global
description: >
  2-link SCARA starting next to the singular configuration q2 = 0 at (-0.05, 0.72) m, leaving it on
  joint-space feedback and tracking the Cartesian circle of Sec. 5.1.

robot:
  kind: planar
  gravity: [0.0, 0.0]          # horizontal plane: gravity acts along the joint axes
  # CHOICE l1 = l2 = 0.3609 m: the start (-0.05, 0.72) m (|p| = 0.72173 m) is reachable only if
  # l1 + l2 >= 0.72173 m, and h_E1 >= 0 overlaps f_E1 <= 0 only if the reach at q2 = pi/15 is
  # <= 0.718 m; with l1 = l2 both hold for 0.36087 m <= l <= 0.36097 m.
  # CHOICE inertial parameters: a light SCARA arm (aluminium links, elbow motor on link 1).
  links:
    - {length: 0.3609, mass: 1.6, com: [0.18, 0.0], inertia: 0.020}
    - {length: 0.3609, mass: 0.8, com: [0.16, 0.0], inertia: 0.010}

task:
  r: {kind: joint}             # Eq. (6): r = q, J_r = I
  x: {kind: cartesian}         # Eq. (5): x = p, the tip of link 2

potential:
  order: 4                     # N

regions:
  reaching:                    # regions in r = q, Eqs. (7)-(8), (28)-(29)
    external:
      # Eq. (7): h_E1 = b_E1^2 - q2^2 >= 0 around the singular configuration q2 = 0.
      - kind: joint
        joint: 2
        center: 0
        half_width: pi/15      # b_E1
        # SCALED k_rE1 = 100 x 200: P_R as printed stores only 1.7e-4 J (P_E: 0.057 J), too little to
        # carry the arm across the flat P_R/P_E plateau (q2 ~ 0.18..0.45, slope < 1e-4) under K_s.
        k_r: 20000
    internal:
      # Eq. (8): h_I11 = (q2 - pi)^2 - b_I11^2 <= 0 around q2 = pi.
      # CHOICE k_rI11 = k_rE1 (not printed).
      - kind: joint
        joint: 2
        center: pi
        half_width: pi/10      # b_I11
        k_r: 20000
  desired:                     # regions in x = p, Eqs. (24)-(27), (34)-(39)
    external:
      - center: [0.0, 0.0]     # p_E1
        semi_axes: [0.718, 0.718]   # a_11 = a_12
        order: 2               # n_E1
        kappa: 0.65            # kappa_E1
        k_x: 6000              # k_xE1
        # (paper_5_1_singularity: c = 0.6 m, kappa_w1 = 0.8)
        # CHANGED c = 0.65 m, kappa_w1 = 0.7 (header)
        weight: {semi_axes: [0.65, 0.65], kappa: 0.7, beyond_reference_region: true}
    internal:
      - center: [0.0, 0.0]     # p_I11
        semi_axes: [0.112, 0.112]   # b_111 = b_112
        order: 2               # n_I11
        kappa: 1.61            # kappa_I11, CHANGED from 1.5 (header)
        k_x: 40000             # k_xI11, CHANGED from 200000 (header)
        # CHOICE k_c11 = 6 (= k_T1/3 > k_T1/N): the offset k_c P_Imax keeps the internal region
        # higher than any point of P_T (Eq. 40); scaled with k_T1.
        k_c: 6
        # CHANGED d = 0.31 m, kappa_w11 = 0.59 (header; paper_5_1_singularity: 0.25 m, 0.7)
        weight: {semi_axes: [0.31, 0.31], kappa: 0.59}
    task:                      # Eq. (27): absolute boundary positions per side
      lower: [-0.51, -0.51]    # p_b1k where p_1k <= p_d1k
      upper: [0.51, 0.51]      # p_b1k where p_1k >  p_d1k
      # SCALED k_T1 = 60 x 0.3: task-region stiffness; as printed the soft side (x_b - x_d ~ 0.9 m)
      # gives ~0.6 rad/s tracking bandwidth (error ~1 cm); k_T1 = 9: 2.2 mm, 18: 0.75 mm over the
      # last period. The stiff side (x_b - x_d down to 0.06 m) limits it at 1 kHz: k_T1 = 60 diverges.
      k_T: 18

trajectory:                    # Eqs. (48)-(49): p_d = p_c + w(p) p_v(t)
  constant: [-0.35, 0.13]
  # CHANGED radius 0.1 -> 0.05 m (header)
  varying: ["0.05*cos(0.4*t - pi/2)", "0.05*sin(0.4*t - pi/2)"]
  period: 2*pi/0.4

controller:                    # Eqs. (53)-(54)
  # SCALED k_p = 0.1, K_s = 0.01 (paper 1, 0.0005; its torque units are unknown). K_s/M ~ 0.05..0.3
  # 1/s: damped, yet slow enough to coast over the plateau (K_s >= 0.03 stalls at |x| ~ 0.715 m);
  # k_p >= 0.3 makes the P_E descent underdamped (dive, det_B -> 0, NaN).
  k_p: 0.1
  alpha_x: 1
  alpha_r: 1
  K_s: [0.01, 0.01]

adaptation:                    # Eq. (55)
  # CHOICE theta_d: the base parameters of the planar chain derived by regfb (4 for 2 links);
  # the paper prints L_d with 2 entries, one value is used for all.
  # SCALED L_d = 0.01 (10x): faster adaptation; with much larger L_d the transient through the
  # weight band excites theta_hat strongly (L_d = 1 stalls the arm on the plateau).
  L_d: [0.01]
  theta0: nominal              # theta_hat(0) from the robot section (the model is 20 % off)

simulation:
  # CHOICE true plant: 20 % heavier than the model.
  plant:
    - {mass: 1.92, com: [0.19, 0.0], inertia: 0.024}
    - {mass: 0.96, com: [0.17, 0.01], inertia: 0.012}
  # q(0) puts the tip at (-0.05, 0.72) m with q2 > 0 (elbow left), q2 = 0.02704 rad.
  q0: [1.6266085, 0.0270418]
  qd0: [0.0, 0.0]
  duration: 60
  checks:                      # regfb simulate exits 1 if a bound is exceeded
    tracking_error_max_last_period: 1.0e-3   # m, the acceptance target (README)
  rate_hz: 3000               # CHANGED from 1000 (header)
  mode: sampled
  backend: c
  rtol: 1.0e-9
  atol: 1.0e-11

codegen:
  prefix: regfb_p51g

# `regfb lint` findings that the paper's printed numbers imply (README, Sec. 5.1 "What `regfb
# lint` finds" and "Known limits"): accepted, still printed, so `regfb lint` exits 0.
lint:
  accept:
    - condition: task_region
      where: feature 0
      reason: the printed task region (+-0.51 m) misses part of the reference region (Remark 5(ii)); paper's numbers
    - condition: weight_region
      where: external weight region of feature 0
      reason: the printed circle lies beyond the reference region kappa_E a (beyond_reference_region, README)
    - condition: equilibrium
      where: unstable*
      reason: the tops of P_R at q2 = 0 and q2 = pi (Eqs. 7-8) attract no motion
    - condition: plateau
      where: "*"
      reason: N = 4 gives P_R and P_E zero slope at their boundaries (README, Known limits (ii))
