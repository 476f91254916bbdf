"""Stage 6, checks: verification of generated code against the symbolic model, the static lint of
the paper's conditions, the sampled-data analysis and the comparison helpers behind
:mod:`regfb_codegen.testing`.
"""
