"""Section ``codegen``: the code-generation options (docs/spec.md, ``codegen``): the C prefix
(default ``regfb_`` + name), the real type, the integrator and whether the gains are runtime
parameters. Reads ``state.name``.
"""

from __future__ import annotations

import re
from typing import Any

from regfb_codegen.core.reserved import prefix_problem
from regfb_codegen.load.checker import Checker
from regfb_codegen.load.messages import describe
from regfb_codegen.load.state import LoadState
from regfb_codegen.spec.types import Codegen

__all__ = ["KEY", "read", "PREFIX_RE", "MAX_PREFIX"]

#: The top-level key this module reads.
KEY = "codegen"

PREFIX_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
MAX_PREFIX = 40


def read(value: Any, chk: Checker, state: LoadState) -> Codegen:
    """Read ``codegen``.

    Parameters
    ----------
    value : Any
        The plain YAML data under ``codegen``.
    chk : Checker
        Locates and raises the errors.
    state : LoadState
        Gives ``name`` (optional section: the builder passes ``{}`` when absent).

    Returns
    -------
    Codegen
        The options with their defaults filled in.

    Raises
    ------
    SpecError
        For the first problem, located at its key.
    """
    c = chk
    name = state.name
    m = c.mapping(value, "codegen", (), ("prefix", "real", "integrator", "gains"))
    if "prefix" in m:
        prefix = c.string(m["prefix"], "codegen.prefix", "a C identifier")
        path = "codegen.prefix"
    else:
        prefix = "regfb_" + re.sub(r"[^A-Za-z0-9_]", "_", name)
        path = "name"
    origin = (
        ""
        if path == "codegen.prefix"
        else " (the default prefix derived from name; set codegen.prefix)"
    )
    if len(prefix) > MAX_PREFIX or not PREFIX_RE.fullmatch(prefix):
        raise c.error(
            path,
            "expected a C identifier (letters, digits and '_', not starting with a digit, "
            f"at most {MAX_PREFIX} characters) as codegen.prefix, found "
            f"{describe(prefix)}{origin}",
        )
    c.identifier_problem(
        path,
        "" if path == "codegen.prefix" else "the default prefix (regfb_ + name) ",
        prefix,
        prefix_problem(prefix),
        f"; choose another prefix (e.g. 'regfb_{re.sub('_+', '_', prefix).strip('_')}')"
        if path == "codegen.prefix"
        else "; set codegen.prefix",
    )
    real: Any = c.choice(m.get("real", "double"), "codegen.real", ("double", "float"))
    integrator: Any = c.choice(
        m.get("integrator", "euler"), "codegen.integrator", ("euler", "trapezoidal")
    )
    gains: Any = c.choice(m.get("gains", "constant"), "codegen.gains", ("constant", "runtime"))
    return Codegen(prefix=prefix, real=real, integrator=integrator, gains=gains)
