"""Stage 1, the spec: the frozen dataclasses a YAML spec is validated into (``docs/spec.md``).

The types know nothing of YAML, CasADi or code generation; :mod:`regfb_codegen.load` builds them
from a file.
"""

from regfb_codegen.spec.types import *  # noqa: F403
from regfb_codegen.spec.types import __all__ as __all__
from regfb_codegen.spec.types import nearest_line as nearest_line
