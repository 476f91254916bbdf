"""What every writer of a generated folder shares: one :class:`RenderContext` per model.

The context checks the names the files are built from (the spec name names the folder,
``codegen.prefix`` every C symbol), computes the header comment, the records of the generated
functions (:mod:`regfb_codegen.emit.functions`), the core printed by
:mod:`regfb_codegen.emit.cemit`, the golden vectors (:mod:`regfb_codegen.emit.vectors`) and the
context of the C templates, each once and on first use. The writers
(:mod:`regfb_codegen.emit.writers`) turn it into files; :func:`RenderContext.for_model` keeps the
contexts of the last few models, so that the backends (:mod:`regfb_codegen.run.backends`) render
each part once per process.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from functools import cached_property
from typing import Any, TypeVar

from regfb_codegen.core.escape import c_string
from regfb_codegen.core.reserved import prefix_problem
from regfb_codegen.emit.cemit import emit
from regfb_codegen.emit.firmware_context import firmware_context, function_named, fw_structs
from regfb_codegen.emit.functions import Func, function_records
from regfb_codegen.emit.text import c_real, comment_c, comment_hash, generator_version, header_lines
from regfb_codegen.emit.vectors import golden_vectors
from regfb_codegen.errors import GenerationError

__all__ = ["RenderContext"]

_T = TypeVar("_T")

#: How many models :meth:`RenderContext.for_model` keeps a context for.
_CACHE_SIZE = 8
_CACHE: dict[int, tuple[Any, RenderContext]] = {}


class RenderContext:
    """Everything the writers share about one model; parts are computed on first use.

    Parameters
    ----------
    model : Model
        A built model (:class:`regfb_codegen.model.Model` or an object with the same
        attributes: ``spec.name``, ``spec.sha256``, ``spec.codegen.prefix``, ``functions``).

    Raises
    ------
    GenerationError
        When the spec name cannot name a folder or ``codegen.prefix`` is not a usable C
        identifier.
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        spec = model.spec
        self.spec_name = str(spec.name)
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.\-]*", self.spec_name):
            raise GenerationError(f"spec name {self.spec_name!r} cannot name a folder")
        self.spec_sha256 = str(getattr(spec, "sha256", "") or "")
        self.prefix = str(spec.codegen.prefix)
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", self.prefix):
            raise GenerationError(f"codegen.prefix {self.prefix!r} is not a usable C identifier")
        problem = prefix_problem(self.prefix)
        if problem:
            raise GenerationError(f"codegen.prefix {self.prefix!r} {problem}")
        self.P = self.prefix.upper()
        self.version = generator_version()
        self.header = header_lines(self.spec_name, self.spec_sha256, self.version)
        self.descriptions: Mapping[str, str] = getattr(model, "descriptions", None) or {}
        self._memo: dict[str, Any] = {}

    @classmethod
    def for_model(cls, model: Any) -> RenderContext:
        """The context of ``model``, shared by the callers of the same model object.

        Parameters
        ----------
        model : Model
            A built model (not changed afterwards: the parts are cached).

        Returns
        -------
        RenderContext
            The same object for the same model while it is among the last few asked for.
        """
        hit = _CACHE.get(id(model))
        if hit is not None and hit[0] is model:
            return hit[1]
        ctx = cls(model)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[id(model)] = (model, ctx)
        return ctx

    def cached(self, key: str, compute: Callable[[], _T]) -> _T:
        """``compute()``, computed once per context and key (the writers' rendered files).

        Parameters
        ----------
        key : str
            What is cached (a writer's name).
        compute : callable
            Computes it.

        Returns
        -------
        object
            The cached value.
        """
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    # -- the functions ----------------------------------------------------------------------
    @cached_property
    def functions(self) -> list[Func]:
        """The generated functions (:func:`regfb_codegen.emit.functions.function_records`)."""
        return function_records(self.model, self.prefix, self.descriptions)

    def function(self, name: str) -> Func:
        """The record of the generated function ``name``."""
        return function_named(self.functions, name)

    @property
    def is_regfb_model(self) -> bool:
        """A model built by :func:`regfb_codegen.build` (it gets the firmware interface, the
        golden vectors and the bare-metal targets); stand-in models get the plain C and Python."""
        return all(n in self.model.functions for n in ("controller_tunable", "kinematics",
                                                        "desired"))

    # -- C ----------------------------------------------------------------------------------
    @property
    def real(self) -> str:
        """Default precision of the generated C: the spec's ``codegen.real`` (``double``)."""
        real = str(getattr(self.model.spec.codegen, "real", "double") or "double")
        if real not in ("double", "float"):
            raise GenerationError(f"codegen.real {real!r} is not 'double' or 'float'")
        return real

    def c_real(self, value: float) -> str:
        """A finite constant as ``P_REAL_C(double, float)`` (:func:`regfb_codegen.emit.text.c_real`)."""
        return c_real(value, self.prefix)

    @cached_property
    def core(self) -> tuple[bytes, bytes]:
        """``(P_core.c, P_core.h)`` printed by :func:`regfb_codegen.emit.cemit.emit`."""
        c_text, h_text = emit(
            {f.core_name: f.function for f in self.functions},
            prefix=self.prefix,
            header_name=f"{self.prefix}_core.h",
            head_comment=comment_c(self.header),
            real=self.real,
            descriptions={f.core_name: f.description for f in self.functions},
        )
        return c_text.encode("utf-8"), h_text.encode("utf-8")

    def _dims(self) -> list[dict[str, Any]]:
        m = self.model
        table = [
            ("N_JOINTS", getattr(m, "n", None), "joints n"),
            ("N_X", getattr(m, "nx", None), "dimension of the task variable x"),
            ("N_R", getattr(m, "nr", None), "dimension of the task variable r"),
            ("N_FEATURES", getattr(m, "m", None), "feature points m"),
            ("N_THETA", len(getattr(m, "theta_names", ()) or ()) or None, "base parameters p"),
            ("N_PI", len(getattr(m, "pi_names", ()) or ()) or None, "standard inertial parameters"),
        ]
        return [
            {"macro": f"{self.P}_{k}", "value": int(v), "doc": doc}
            for k, v, doc in table
            if isinstance(v, int) and not isinstance(v, bool)
        ]

    @cached_property
    def vector_sets(self) -> list[Any]:
        """The golden vectors of the functions (:func:`regfb_codegen.emit.vectors.golden_vectors`)."""
        return golden_vectors(self.model, [f.name for f in self.functions])

    @cached_property
    def fw_structs(self) -> dict[str, dict[str, Any]]:
        """The structs of ``P_fw.h`` (:func:`regfb_codegen.emit.firmware_context.fw_structs`)."""
        return fw_structs(self.model, self.functions, self.prefix)

    @cached_property
    def c_context(self) -> dict[str, Any]:
        """The context of the C templates (and of the build files and the host simulation)."""
        funcs = []
        for f in self.functions:
            funcs.append(
                {
                    "name": f.name,
                    "c_name": f.c_name,
                    "core_name": f.core_name,
                    "macro": f.macro,
                    "ios": f.ios,
                    "c_doc": f.c_doc(),
                    "c_params": f.c_params(),
                    "core_args": f.core_args(),
                    **f.sizes(),
                }
            )
        theta0 = tuple(getattr(self.model, "theta_hat0", ()) or ())
        return {
            "header_c": comment_c(self.header),
            "header_sh": comment_hash(self.header),
            "prefix": self.prefix,
            "P": self.P,
            "guard": f"{self.P}_H_INCLUDED",
            "spec_name": self.spec_name,
            "spec_name_c": c_string(self.spec_name),
            "spec_sha256": self.spec_sha256,
            "spec_sha256_c": c_string(self.spec_sha256),
            "version": self.version,
            "version_c": c_string(self.version),
            "real": f"{self.prefix}_real",
            "default_real": self.real,
            "dims": self._dims(),
            "theta_hat0": ", ".join(self.c_real(v) for v in theta0),
            "functions": funcs,
            "ex": self._example(),
            "fw": (firmware_context(self.model, self.functions, self.prefix, self.vector_sets)
                   if self.is_regfb_model else {}),
            "regfb_model": self.is_regfb_model,
        }

    def _example(self) -> dict[str, Any]:
        """``example_main.c``: one call of the controller at the simulation's start."""
        ctrl = self.function("controller")
        sim = getattr(self.model.spec, "simulation", None)
        known = {
            "q": tuple(getattr(sim, "q0", ()) or ()),
            "qd": tuple(getattr(sim, "qd0", ()) or ()),
            "theta_hat": tuple(getattr(self.model, "theta_hat0", ()) or ()),
        }
        decls = []
        for a in ctrl.inputs:
            values = known.get(a.name, ())
            if len(values) != a.numel:
                values = (0.0,) * a.numel
            text = ", ".join(self.c_real(v) for v in values)
            real = ctrl.real
            if a.scalar:
                decls.append(f"const {real} {a.name} = {text};")
            else:
                decls.append(f"const {real} {a.name}[{a.numel}] = {{{text}}};")
        for a in ctrl.outputs:
            decls.append(f"{ctrl.real} {a.name}[{a.numel}];")
        return {
            "c_name": ctrl.c_name,
            "decls": decls,
            "call_args": ", ".join(a.name for a in ctrl.inputs + ctrl.outputs),
            "outputs": [
                {"name": a.name, "macro": f"{ctrl.macro}_{a.name.upper()}_SIZE"}
                for a in ctrl.outputs
            ],
        }
