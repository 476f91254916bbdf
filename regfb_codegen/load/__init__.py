"""Stage 3a, loading: read a YAML spec, validate it key by key (errors name the file, the key
path and the line) and return a frozen :class:`regfb_codegen.spec.Spec`.
"""

from regfb_codegen.load.loader import load_spec

__all__ = ["load_spec"]
