"""Stage 0, the foundation: safe constant expressions, escaping of spec text, reserved names,
input limits, correctly rounded numerics and the reference evaluator of CasADi functions.

Depends on nothing else in regfb except :mod:`regfb_codegen.errors`.
"""
