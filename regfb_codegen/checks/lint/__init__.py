"""`regfb lint`: check the conditions the global-convergence theorem relies on, by sampling.

The theorem of Sec. 4 (Remarks 2, 5, 6 and Appendix B) needs geometric conditions that neither
the loader nor a simulation checks everywhere. :func:`lint` samples the joint space (uniformly
over a window, plus configurations projected onto every region boundary) and, for the conditions
that live in x-space, the x-space regions themselves and the trajectory over one period. Every
check works on the model's functions (``kinematics``, ``potential_x``, ``potential_r``,
``weight``, ``desired``) and on the spec's region functions (:mod:`regfb_codegen.symbolic.regions`), so it
is independent of how the robot's kinematics are built.

Definitions (``s_k = +1`` for an external r-component, ``-1`` for an internal one)

- **r-feedback acts** at q where some component has ``s_k h_k(r(q)) > 0`` (inside an external
  region, ``h_E > 0``, Eq. 18, or an internal one, ``h_I < 0``, Eq. 19). These are exactly the
  open sets where ``P_R`` (28)-(29) is not constant; the boundary ``h = 0`` is excluded because
  ``Delta eps_r`` of (33) carries the factor ``h^(N-1)`` and vanishes there.
- **x-feedback acts (is feasible)** at q where, for every feature i, ``f_Ei(x_i) < 0`` and every
  ``f_Iij(x_i) > 0`` (Eqs. 20-21), open sets again.
- **Covered**: r-feedback acts or x-feedback acts. Points where a feedback acts but its gradient
  vanishes (the centre of an r-region, a saddle) are not coverage gaps; the equilibrium search
  reports them.
- **Margins** are first-order distances to a boundary, ``g / |grad g|``: in joint space for
  coverage (rad for revolute joints), in x for the overlap at r-boundaries, in r for the overlap
  at x-boundaries.
- ``g(q, t) = k_p (alpha_x J_x' Delta eps_x + alpha_r J_r' Delta eps_r)``, the gradient in q of
  ``U = P_D(x(q); x_d) + P_R(r(q))`` with ``x_d = x_d(x(q), t)`` held (Eq. 41); its square is the
  second term of (59). An **equilibrium** is a zero of g away from x_d (t frozen); ``g_ref`` is the
  median of ``|g|`` over the uniform joint samples (at t = 0), the scale of "tiny".

Conditions (finding ``condition`` names), each finding with a witness ``{q, x, t}``:

``coverage``
    every sampled configuration is covered. Violation: an uncovered sample (the deepest in the gap).
``overlap``
    Remark 2, one finding per boundary: on an r-boundary ``h_k = 0`` not inside another r-region,
    x-feedback acts; on an x-boundary ``f_E = 0`` or ``f_I = 0``, r-feedback acts; the smallest
    margin is reported. Violation: margin <= ``overlap_min``.
``conditioning_x``, ``conditioning_r``
    ``sigma_min/sigma_max`` of J_x where x-feedback acts or w > 0, of J_r where r-feedback acts,
    sampled then minimised locally (SLSQP inside the set). Violation: below ``cond_min``. With
    several feature points also the rows of J_x of each point where that point's x-feedback acts
    or ``w_i > 0`` (measured ``feature``). For an image variable the witness's Jacobian is split
    as ``J = (dx/dp) J_p``, the camera's interaction matrix restricted to the point's coordinates
    times the point Jacobian, each with its ratio (``camera_factor_ratio``,
    ``point_jacobian_ratio``), so that a singular J_x is traced to the camera or to the arm.
``task_region``
    Remark 5(ii): ``f_Ti(x; x_d(x, t)) <= 0`` on the external reference region ``f_Eri <= 0``
    (its boundary and interior) for t over one period. Violation: ``f_T > 0`` at a reachable x
    (a "warning" if no such x is reachable); the message says whether some x is outside the task
    region at every t.
``weight_region``
    Eq. (47) / (B.6): ``w = 0`` wherever ``f_Er > 0`` and wherever ``f_Ir <= 0`` (x-space samples
    of the weight and reference regions and the images of the joint samples), and ``w = 0``
    wherever r-feedback acts (with several feature points every ``w_i``: the cross term
    ``x_a' J_x^+' J_r' Delta eps_r`` of (B.5) couples all points to the one r). Violation, or
    "warning" when the region opts out with
    ``weight.beyond_reference_region: true``, with the measured consequence: the largest
    ``|dP_E/dx|`` of (35) (``|dP_Iij/dx|`` of (38)) where w > 0 outside (inside) the reference
    region, and the largest ``w |dP/dx|``.
``det_B``
    Eq. (53) inverts ``B = I - J_x^+ A J_x``; with ``J_x J_x^+ = I``, ``det B = det(I - A(x, t))``
    (``= 1 - dw/dx' u``), sampled on each weight band (where ``dw/dx != 0``) for t over one
    period, then minimised (Nelder-Mead); one finding per band. Violation: ``det B <=
    det_margin`` at a reachable x. (Where J_x is singular the controller's guarded pseudo-inverse
    differs; ``conditioning_x`` reports those places.)
``equilibrium``
    zeros of g away from x_d, found by Levenberg-Marquardt on g = 0 from many starts (uniform,
    on the boundaries and deepest inside every region; t frozen at 0, T/4, T/2, 3T/4), grouped
    by the sides of the region boundaries they lie on, and classified:
    a non-zero regional error that its own Jacobian maps to zero (``J' Delta eps = 0``, a
    singular J) is a violation; otherwise the Hessian of U decides: negative curvature at the
    saddle of Remark 5(iv) (``f_I >= 0 > f_Ir``) is "info", negative curvature elsewhere (e.g.
    the centre of an r-region where ``grad h = 0``, the tops of the joint potentials (7)-(8): at
    rest there ``tau = Y_d theta_hat``) is an unstable equilibrium, "warning" by default
    (``unstable_severity``); no negative curvature and U rising all around is a spurious local
    minimum, a violation; U level or falling nearby is flat ground (counted under ``plateau``).
    A message says when the r- and x-terms cancel each other rather than both vanish.
``task_inside_external``
    x-feedback only where x is feasible: the task region (``f_Ti < 0``, where ``P_Ti`` of (39)
    has a gradient) must lie inside the external region ``f_Ei <= 0`` of Eq. (20), else the
    controller asks for x-feedback where x is not measured (outside a camera's field of view:
    measured x-feedback would jump to zero at ``f_E = 0``). Samples: the box ``[lower, upper]``
    that contains every task region, a shell just outside ``f_E = 0`` and the images of the joint
    samples, at every sampled t; x-feedback acts where the feature's ``Delta eps_x`` (the model's
    ``potential_x`` with ``x_d(x, t)``) is non-zero. The reach beyond ``f_E = 0`` is measured
    along the ray from the region's centre (bisection). Violation for an image x (a reachable
    witness), "warning" for a Cartesian or joint x (x is computed from q there, but Eq. 20 makes
    ``f_E <= 0`` the feasible part, e.g. away from a singularity of J_x) or when no such x is
    reachable. (Inside an internal region ``f_I <= 0`` the product of Eq. (40) masks ``P_T``.)
``camera_depth``
    a pinhole camera images points behind it too (mirrored): wherever x-feedback of a point acts
    or ``w_i > 0`` (and, for an image r, wherever r-feedback acts) the point must be in front of
    the camera, depth ``Z > 0`` in the camera frame. Violation: a joint or boundary sample with
    ``Z <= 0`` there.
``periodicity``
    on a continuous revolute joint (r = q) every representation ``q_j + 2 pi k`` of a pose must
    get the same r-region functions (docs/theory.md, "Periodic joints"): each component
    ``h_k`` at every joint and boundary sample, shifted by ``2 pi k`` (k = -1, 1) on each
    continuous joint in turn. Violation: a sample where r-feedback acts in one representation
    and not in the other (the pose has no feedback when the encoder reports it the other way,
    e.g. an expression written for the unwrapped angle); "warning": h differs by more than
    ``1e-9 (1 + |h|)`` without changing where r-feedback acts.
``sampled_loop``
    the sampled loop away from the goal: ``T rho(dq_r/dq)`` (T = 1 / ``simulation.rate_hz``, rho
    the spectral radius of the Jacobian of q_r-dot (53) in q) at every joint sample and four
    times of the period. The firmware holds ``tau_k`` over T and with it the predicted
    ``qdd_r = (dq_r/dq) qd``: explicit Euler for the modes of ``qd = qd_r(q) + s``, stable only
    for ``T |lambda| < 2`` with a linear q_r-dot and an exact model, and measured stricter
    (:mod:`.conditions.sampled_loop`). ``T rho > sampled_rho_max`` (default 0.5) is a
    ``sampled_severity`` finding ("warning" by default, the theorem being continuous-time); the
    fix names the gain of the dominant term (a region's ``k_x`` or ``k_r``, ``alpha_x``,
    ``alpha_r``) and the factor ``T rho / sampled_rho_max`` to lower it by (or the rate to raise).
``plateau``
    the uniform samples (t = 0) with ``|g| < plateau_rel * g_ref`` away from x_d, with the search
    end points on flat ground, split into connected pieces of the joint window: "warning" with
    the extent of each piece of at least 3 members (the arm must coast across it; e.g. the band
    after the joint region of the 5.1 spec, where ``P_R`` and ``P_E`` both have zero slope for
    N = 4, or a part of the reference region outside the task region).

Every x-space check is done per feature point i (findings carry ``measured["feature"]``); with
several points the x-space samples put the other points at their external centres (where their
weights are 1 and their blocks of A vanish) and the witness's inverse kinematics targets only
point i (the others go where the arm takes them,
:meth:`~regfb_codegen.checks.lint.context.LintContext.wx`). Region labels are
``desired.external[0].f_E`` for one point and ``desired[i].external[0].f_E`` for several.
Image variables need nothing else: every check works on the model's functions and on the region
functions in image coordinates, and the tolerances in x scale with the size of the x-regions.
The new checks (``task_inside_external``, ``camera_depth``) draw from their own random stream
and run last, so the findings of the other checks do not depend on them.

When a condition holds, an "info" finding reports its tightest sample. ``LintReport.ok`` is
false when any violation is not waived (``regfb lint`` exits 1).

Every finding has a place label ``where`` (the band, region, boundary, ``feature i``, the kind
and region sides of an equilibrium; ``id`` = ``condition:where``) and, where it can be computed,
a ``fix``: which keys to change, in which direction and by how much (the weight-region bounds
of Eq. 47, the band width that lifts det B, ``sqrt(1 + f_T)`` on the task region's half-widths,
``k_c`` above ``k_T / N``, the order N behind a flat band, the missing overlap margin). The
spec's ``lint.accept`` waivers (:mod:`.waivers`, docs/spec.md ``lint``) mark the findings that
are inherent; a waived violation is printed as such and does not fail the run. Text lines are
wrapped at 100 characters; ``--json`` has every number.

The joint window: each joint over its whole range. A joint with a declared range
(``robot.joint_limits``) is sampled over ``[lower, upper]``. A continuous revolute joint is
sampled over one turn, ``[c - pi, c + pi]``, with c the midpoint of the joint bands of the spec
on that joint (0 when there are none): every region on its angle is 2 pi-periodic (the wrapped
bands and superellipses of :mod:`regfb_codegen.symbolic.regions`; ``periodicity`` checks the
rest), so each pose appears once, and a joint region centred at pi is not cut at +-pi. A
prismatic joint without a declared range gets the same window (in m); ``q_range`` overrides it
all. The r-regions are evaluated at the sampled q, as the controller does.

How the package is laid out: :mod:`.settings` (:class:`LintSettings`, the options of
:func:`lint`), :mod:`.report` (:class:`Finding`, :class:`LintReport`), :mod:`.geometry` (the region
functions as CasADi functions), :mod:`.evaluator` (batch evaluation), :mod:`.describe` (where
samples lie, in words), :mod:`.context` (:class:`~.context.LintContext`, built once per run: the
samples, the shared helpers and the random streams), one module per check in
:mod:`.conditions` (each exports a ``CHECK``: its name, the conditions it produces, its random
stream and ``run(ctx)``), :mod:`.registry` (``CHECKS``, in run order), :mod:`.waivers` (the
spec's ``lint.accept``) and :mod:`.runner` (:func:`lint`).
"""

from regfb_codegen.checks.lint.report import CONDITIONS, SEVERITIES, Finding, LintReport
from regfb_codegen.checks.lint.runner import lint
from regfb_codegen.checks.lint.settings import LintSettings

__all__ = ["Finding", "LintReport", "LintSettings", "lint", "SEVERITIES", "CONDITIONS"]
