"""Stage 3b, the model: the regional feedback law of Li and Cheah (Automatica 2013) built from a
spec as a frozen :class:`Model` of named CasADi functions (``docs/theory.md``).
"""

from regfb_codegen.model.build import build
from regfb_codegen.model.model import (
    GENERATED_FUNCTIONS,
    OPTIONAL_GENERATED_FUNCTIONS,
    RUNTIME_GAINS_FUNCTIONS,
    Model,
    gains_mode,
    generated_names,
)

__all__ = ["Model", "build", "GENERATED_FUNCTIONS", "OPTIONAL_GENERATED_FUNCTIONS",
           "RUNTIME_GAINS_FUNCTIONS", "generated_names", "gains_mode"]
