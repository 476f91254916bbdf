"""The steps that build the regional feedback law of Li and Cheah (Automatica 2013) from a spec.

:func:`regfb_codegen.model.build.build` calls them in this order; each takes the spec, the
:class:`~regfb_codegen.model.law.symbols.Symbols` and the results of earlier steps, and returns a
frozen dataclass of its expressions and named CasADi functions (equations: ``docs/theory.md``):

- :mod:`~regfb_codegen.model.law.gains`: ``k_p``, ``alpha_x``, ``alpha_r``, ``K_s``, ``L_d``;
- :mod:`~regfb_codegen.model.law.dynamics`: the robot, Eqs. (1)-(2), its base parameters and
  the model functions ``regressor``, ``dynamics``, ``plant``;
  - :mod:`~regfb_codegen.model.law.friction`, used by it: the joints' friction and armature
    (the regressor's extra columns, the plant's friction terms);
- :mod:`~regfb_codegen.model.law.symbols`: the sizes and every SX symbol of the law;
- :mod:`~regfb_codegen.model.law.kinematics`: ``x(q)``, ``r(q)`` and their Jacobians, (3)-(6);
- :mod:`~regfb_codegen.model.law.task`: the feature-point blocks of ``x`` and ``x_d``;
- :mod:`~regfb_codegen.model.law.potentials`: ``P_R``, ``P_D`` and the regional errors, (28)-(46);
- :mod:`~regfb_codegen.model.law.desired`: the weight (A.1)-(A.3); ``x_d``, ``A``, ``xd_f``
  (48)-(52);
- :mod:`~regfb_codegen.model.law.visibility`: the same with a visibility flag per feature point;
- :mod:`~regfb_codegen.model.law.reference`: the pieces of ``qd_r`` (53), with the guarded
  ``J_x^+``;
- :mod:`~regfb_codegen.model.law.law`: ``qd_r``, ``qdd_r``, ``s`` (53), ``tau`` (54),
  ``dtheta_hat/dt`` (55);
- :mod:`~regfb_codegen.model.law.variants`: the law on the model's prediction and on
  measurements, with fixed or runtime gains (the ``controller*`` and ``q*_ref`` functions);
- :mod:`~regfb_codegen.model.law.lyapunov`: ``V`` (58) and the right side of (59);
- :mod:`~regfb_codegen.model.law.diagnostics`: the ``diagnostics`` functions;
- :mod:`~regfb_codegen.model.law.parameters`: ``theta_hat(0)`` and the plant's parameters.
"""

__all__: list[str] = []
