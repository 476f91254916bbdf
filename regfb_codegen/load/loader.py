"""Reading and validating a spec file (stage 1 of the pipeline).

:func:`load_spec` reads a YAML file with a :class:`yaml.SafeLoader` subclass that records the
1-based line of every mapping key and sequence item under its key path
(``regions.desired.external[0].kappa``, ``robot.links[1].mass``), validates every section against
the layout of ``specs/paper_5_1_singularity.yaml`` and the constraints the paper states, and
returns a frozen :class:`~regfb_codegen.spec.Spec`. Every problem is reported as one
:class:`~regfb_codegen.errors.SpecError` naming the file, the line, the key path, what was
expected and what was found. The key reference is ``docs/spec.md``.
"""

from __future__ import annotations

import datetime as _dt
import difflib
import hashlib
import math
import os
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import yaml

from regfb_codegen.core.escape import describe_char, message_text, unsafe_char
from regfb_codegen.core.expr import constant_value, parse_expression
from regfb_codegen.core.limits import (
    LIMITS_DOC,
    MAX_ABS_NUMBER,
    MAX_FEATURE_POINTS,
    MAX_FILE_BYTES,
    MAX_LINKS,
    MAX_ORDER,
    MAX_RATE_HZ,
    MAX_REGIONS,
    MAX_SEED,
    MAX_STEPS,
    MAX_YAML_NESTING,
    MAX_YAML_NODES,
    MIN_RATE_HZ,
)
from regfb_codegen.core.reserved import name_problem, prefix_problem
from regfb_codegen.errors import ExpressionError, SpecError
from regfb_codegen.spec.types import (
    Adaptation,
    BoxRegion,
    Camera,
    Codegen,
    Controller,
    DesiredExternal,
    DesiredInternal,
    DHLink,
    ExpressionRegion,
    Feature,
    FeaturePoint,
    JointRegion,
    Link,
    MatchedRegion,
    PlantLink,
    ReachingRegion,
    Robot,
    Sensor,
    SensorRegion,
    Simulation,
    Spec,
    SuperellipseRegion,
    TaskRegion,
    TaskVariable,
    Trajectory,
    Weight,
    nearest_line,
)
from regfb_codegen.symbolic.matching import MatchRequest, resolve_match

#: Metrics of :func:`regfb_codegen.run.simulation.simulate` that ``simulation.checks`` may bound
#: from above (``regfb simulate`` exits 1 when one is exceeded).
CHECK_KEYS = (
    "tracking_error_final",
    "tracking_error_max_last_period",
    "lyapunov_max_increase",
    "vdot_max",
    "torque_max_jump",
    "time_left_r_region",
)

__all__ = ["load_spec", "TRAJECTORY_SAMPLES", "MAX_FILE_BYTES"]

#: Tolerance of the periodicity check ``|x_v(t + period) - x_v(t)|``, relative to the widest
#: axis of the task region (rounding of t + period in the expression is ~1e-15 of it).
PERIODIC_TOLERANCE = 1e-9

#: Samples per trajectory period used to check that x_d(t) stays inside the task region.
TRAJECTORY_SAMPLES = 2000
# The caps (MAX_FILE_BYTES and the others) are in regfb_codegen.core.limits.
MAX_NODES = MAX_YAML_NODES
MAX_NESTING = MAX_YAML_NESTING

NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
PREFIX_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
MAX_NAME = 100
MAX_PREFIX = 40
# Relative slack of the weight-region containment checks of Eq. (47) (c = kappa_E a is allowed).
_CONTAIN_RTOL = 1e-9

_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"
_MERGE_TAG = "tag:yaml.org,2002:merge"


# ----------------------------------------------------------------------------- YAML with lines
class _LineLoader(yaml.SafeLoader):
    """A SafeLoader that builds plain Python data and records the line of every key path.

    Mapping keys must be strings and unique; only the standard ``map``/``seq`` tags and the
    scalars of :class:`yaml.SafeLoader` are accepted. Aliases are expanded, with a cap on the
    number of nodes and on the nesting depth.
    """

    def __init__(self, stream: str, file: str) -> None:
        super().__init__(stream)
        self.file = file
        self.lines: dict[str, int] = {}
        self.root_line = 1
        self._nodes = 0
        self._depth = 0

    def _error(self, message: str, node: yaml.Node, path: str) -> SpecError:
        return SpecError(message, file=self.file, line=node.start_mark.line + 1, key=path or None)

    def compose_node(self, parent: Any, index: Any) -> Any:
        """Compose one node, refusing a nesting deeper than :data:`MAX_NESTING` before PyYAML's
        recursive composer can exhaust the Python stack."""
        self._depth += 1
        try:
            if self._depth > MAX_NESTING + 1:
                event = self.peek_event()
                raise SpecError(
                    f"the document is nested too deeply (at most {MAX_NESTING} levels of "
                    "mappings and lists)",
                    file=self.file,
                    line=event.start_mark.line + 1,
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def build(self) -> Any:
        """Compose the single document of the stream and return it as plain Python data."""
        node = self.get_single_node()
        if node is None:
            return None
        self.root_line = node.start_mark.line + 1
        return self._build(node, "", 0)

    def _build(self, node: yaml.Node, path: str, depth: int) -> Any:
        self._nodes += 1
        if self._nodes > MAX_NODES or depth > MAX_NESTING:
            raise self._error(
                f"the document is too large or too deeply nested (at most {MAX_NODES} nodes "
                f"and {MAX_NESTING} levels, aliases expanded)",
                node,
                path,
            )
        if isinstance(node, yaml.MappingNode):
            if node.tag != _MAP_TAG:
                raise self._error(f"unsupported YAML tag '{node.tag}' on a mapping", node, path)
            out: dict[str, Any] = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise self._error(
                        "expected a string key, found a "
                        + ("list" if isinstance(key_node, yaml.SequenceNode) else "mapping"),
                        key_node,
                        path,
                    )
                if key_node.tag == _MERGE_TAG:
                    raise self._error("YAML merge keys ('<<') are not supported", key_node, path)
                key = self._scalar(key_node, path)
                if not isinstance(key, str):
                    raise self._error(
                        f"expected a string key, found {_describe(key)}", key_node, path
                    )
                bad = next(((i, ch) for i, ch in enumerate(key)
                            if not (ch.isprintable() or ch == " ")), None)
                if bad is not None:  # a key shows up in key paths and messages
                    raise self._error(
                        f"expected a key of printable characters and spaces, found "
                        f"{_describe(key)} with {describe_char(bad[1])} at character "
                        f"{bad[0] + 1}",
                        key_node,
                        path,
                    )
                child = f"{path}.{key}" if path else key
                line = key_node.start_mark.line + 1
                if key in out:
                    raise SpecError(
                        f"duplicate key '{key}' (first given at line {self.lines[child]})",
                        file=self.file,
                        line=line,
                        key=child,
                    )
                self.lines[child] = line
                out[key] = self._build(value_node, child, depth + 1)
            return out
        if isinstance(node, yaml.SequenceNode):
            if node.tag != _SEQ_TAG:
                raise self._error(f"unsupported YAML tag '{node.tag}' on a list", node, path)
            items: list[Any] = []
            for i, item in enumerate(node.value):
                child = f"{path}[{i}]"
                self.lines[child] = item.start_mark.line + 1
                items.append(self._build(item, child, depth + 1))
            return items
        return self._scalar(node, path)

    def _scalar(self, node: yaml.Node, path: str) -> Any:
        try:
            return self.construct_object(node, deep=True)
        except yaml.MarkedYAMLError as exc:
            raise self._error(f"invalid YAML: {exc.problem}", node, path) from None
        except (ValueError, TypeError, OverflowError) as exc:
            text = str(getattr(node, "value", ""))
            if "integer string conversion" in str(exc):  # Python's cap of 4300 digits
                digits = sum(ch.isdigit() for ch in text)
                raise self._error(f"expected a number, at most {MAX_ABS_NUMBER:g} in magnitude "
                                  f"({LIMITS_DOC}), found an integer of {digits} digits",
                                  node, path) from None
            shown = text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"
            raise self._error(f"invalid YAML value '{shown}': {exc}", node, path) from None


# ----------------------------------------------------------------------------- helpers
def _fmt(value: float) -> str:
    """Format a number for a message (at most 12 significant digits)."""
    return f"{value:.12g}"


def _describe(value: Any) -> str:
    """Describe what was found, for messages ("a boolean (true)", "the string 'abc'", ...)."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({'true' if value else 'false'})"
    if isinstance(value, (int, float)):
        text = _fmt(value) if isinstance(value, float) else str(value)
        return "the number " + (text if len(text) <= 20 else text[:17] + "...")
    if isinstance(value, str):
        text = message_text(value)
        text = text if len(text) <= 60 else text[:57] + "..."
        return f"the string '{text}'"
    if isinstance(value, list):
        n = len(value)
        return "an empty list" if n == 0 else f"a list of {n} entr{'y' if n == 1 else 'ies'}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (_dt.date, _dt.datetime)):
        return f"a date ({value})"
    if isinstance(value, bytes):
        return "binary data"
    return f"a value of type {type(value).__name__}"


def _count(value: float) -> str:
    """A count or size for a message: ``12,345``, ``1e+12``, ``an integer of 300 digits``."""
    if isinstance(value, int):
        text = str(value)
        return f"{value:,}" if len(text) <= 16 else f"an integer of {len(text)} digits"
    if math.isfinite(value) and value.is_integer() and abs(value) < 1e16:
        return f"{int(value):,}"
    return _fmt(value)


def _did_you_mean(word: str, options: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


def _child(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _condition(
    name: str, gt: float | None, ge: float | None, lt: float | None, le: float | None
) -> str:
    lower = f"{_fmt(gt)} < " if gt is not None else (f"{_fmt(ge)} <= " if ge is not None else "")
    upper = f" < {_fmt(lt)}" if lt is not None else (f" <= {_fmt(le)}" if le is not None else "")
    if lower and upper:
        return f"{lower}{name}{upper}"
    if lower:  # write "k_r > 0" rather than "0 < k_r"
        bound = gt if gt is not None else ge
        op = ">" if gt is not None else ">="
        return f"{name} {op} {_fmt(bound)}"  # type: ignore[arg-type]
    if upper:
        return f"{name}{upper}"
    return ""


class _Checker:
    """Validation helpers that raise one located :class:`SpecError` per problem."""

    def __init__(self, file: str, lines: dict[str, int], root_line: int) -> None:
        self.file = file
        self.lines = lines
        self.root_line = root_line

    # -- location -------------------------------------------------------------------------
    def line(self, path: str) -> int:
        """Line of ``path`` or of its nearest enclosing key (the document start for the root)."""
        found = nearest_line(self.lines, path)
        return self.root_line if found is None else found

    def error(self, path: str, message: str) -> SpecError:
        return SpecError(message, file=self.file, line=self.line(path), key=path or None)

    def expr_error(self, path: str, exc: ExpressionError, prefix: str = "") -> ExpressionError:
        return ExpressionError(
            prefix + exc.message, file=self.file, line=self.line(path), key=path or None
        )

    # -- structure ------------------------------------------------------------------------
    def mapping(
        self,
        value: Any,
        path: str,
        required: Sequence[str],
        optional: Sequence[str] = (),
        what: str = "",
    ) -> dict[str, Any]:
        """Check that ``value`` is a mapping with all ``required`` keys and no unknown key."""
        allowed = [*required, *optional]
        if not isinstance(value, dict):
            raise self.error(
                path,
                f"expected a mapping{what} with keys {', '.join(allowed)}, found "
                f"{_describe(value)}",
            )
        for key in value:
            if key not in allowed:
                raise self.error(
                    _child(path, key),
                    f"unknown key '{key}' ({_did_you_mean(key, allowed)}allowed: "
                    f"{', '.join(allowed)})",
                )
        for key in required:
            if key not in value:
                where = f" in '{path}'" if path else " at the top level"
                raise self.error(
                    _child(path, key),
                    f"missing key '{key}'{where} (required: {', '.join(required)})",
                )
        return value

    def list_(
        self,
        value: Any,
        path: str,
        *,
        what: str,
        length: int | None = None,
        min_length: int = 0,
        why: str = "",
    ) -> list[Any]:
        """Check that ``value`` is a list of ``length`` (or at least ``min_length``) entries."""
        if length is not None:
            want = f"a list of {length} {what}{why}"
        elif min_length > 0:
            want = f"a list of at least {min_length} {what}{why}"
        else:
            want = f"a list of {what}{why}"
        if not isinstance(value, list):
            raise self.error(path, f"expected {want}, found {_describe(value)}")
        if (length is not None and len(value) != length) or len(value) < min_length:
            raise self.error(path, f"expected {want}, found {_describe(value)}")
        return value

    # -- scalars --------------------------------------------------------------------------
    def number(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        gt: float | None = None,
        ge: float | None = None,
        lt: float | None = None,
        le: float | None = None,
    ) -> float:
        """Return the finite number (or constant expression) ``value``, checking its bounds."""
        cond = _condition(name, gt, ge, lt, le)
        want = f"a number with {cond}" if cond else "a number"
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise self.error(path, f"expected {want}, found {_describe(value)}")
        if isinstance(value, float) and not math.isfinite(value):
            finite = f"a finite number with {cond}" if cond else "a finite number"
            raise self.error(path, f"expected {finite}, found {_fmt(value)}")
        try:
            x = constant_value(value)
        except ExpressionError as exc:
            raise self.expr_error(
                path, exc, f"expected {want} or a constant expression, found {_describe(value)}: "
            ) from None
        shown = _fmt(x) + (f" ('{value}')" if isinstance(value, str) else "")
        if abs(x) > MAX_ABS_NUMBER:
            digits = f" (an integer of {len(str(value))} digits)" if isinstance(value, int) else ""
            raise self.error(
                path,
                f"expected {want}, at most {MAX_ABS_NUMBER:g} in magnitude ({LIMITS_DOC}), "
                f"found {shown}{digits}",
            )
        if (
            (gt is not None and not x > gt)
            or (ge is not None and not x >= ge)
            or (lt is not None and not x < lt)
            or (le is not None and not x <= le)
        ):
            raise self.error(path, f"expected {want}, found {shown}")
        return x

    def integer(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        even: bool = False,
        ge: int | None = None,
        le: int | None = None,
        cap: int | None = None,
    ) -> int:
        """Return the integer ``value`` (integral floats accepted), checking parity and bounds;
        ``cap`` is an upper bound of :mod:`regfb_codegen.core.limits` (reported as such)."""
        if ge is not None and le is not None:
            cond = f"{ge} <= {name} <= {le}"
        elif ge is not None:
            cond = f"{name} >= {ge}"
        elif le is not None:
            cond = f"{name} <= {le}"
        else:
            cond = name
        want = ("an even integer " if even else "an integer ") + cond
        ok = isinstance(value, int) and not isinstance(value, bool)
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value, ok = int(value), True
        if not ok:
            found = _fmt(value) if isinstance(value, float) else _describe(value)
            raise self.error(path, f"expected {want}, found {found}")
        if (
            (even and value % 2)
            or (ge is not None and value < ge)
            or (le is not None and value > le)
        ):
            raise self.error(path, f"expected {want}, found {_count(value)}")
        if cap is not None and value > cap:
            raise self.error(
                path, f"expected {want}, at most {cap} ({LIMITS_DOC}), found {_count(value)}"
            )
        return int(value)

    def at_most(self, path: str, found: float, cap: float, what: str, detail: str = "") -> None:
        """Raise ``at most <cap> <what>, found <found> (<detail>; docs/spec.md, Limits)`` if
        ``found > cap`` (a cap of :mod:`regfb_codegen.core.limits`)."""
        if found > cap:
            raise self.error(path, f"at most {_count(cap)} {what}, found {_count(found)} ("
                             + (f"{detail}; " if detail else "") + f"{LIMITS_DOC})")

    def vector(
        self,
        value: Any,
        path: str,
        name: str,
        *,
        length: int | None = None,
        min_length: int = 0,
        why: str = "",
        gt: float | None = None,
        ge: float | None = None,
    ) -> tuple[float, ...]:
        """Return a list of numbers as a tuple of floats, checking its length and bounds."""
        items = self.list_(
            value, path, what="numbers", length=length, min_length=min_length, why=why
        )
        return tuple(
            self.number(v, _child(path, i), f"{name}[{i}]", gt=gt, ge=ge)
            for i, v in enumerate(items)
        )

    def choice(self, value: Any, path: str, options: Sequence[str]) -> str:
        """Return ``value`` if it is one of the strings ``options``."""
        listed = ", ".join(f"'{o}'" for o in options)
        if not isinstance(value, str) or value not in options:
            hint = _did_you_mean(value, options) if isinstance(value, str) else ""
            raise self.error(
                path,
                f"expected one of {listed}, found {_describe(value)}"
                + (f" ({hint.strip()})" if hint else ""),
            )
        return value

    def string(self, value: Any, path: str, what: str = "a string") -> str:
        if not isinstance(value, str):
            raise self.error(path, f"expected {what}, found {_describe(value)}")
        return value

    def text(self, value: Any, path: str, *, lines: bool) -> str:
        """Free text: a string of printable characters (tabs, and line breaks if ``lines``).

        Free text is escaped wherever it reaches a generated file (:mod:`regfb_codegen.core.escape`);
        control, format (bidirectional overrides, zero-width), separator (U+2028, U+2029),
        surrogate, private-use and unassigned characters are rejected here.
        """
        text = self.string(value, path, "text (a string)")
        bad = unsafe_char(text, newlines=lines)
        if bad is not None:
            i, ch = bad
            allowed = "tabs and line breaks" if lines else "tabs (one line)"
            raise self.error(
                path,
                f"expected printable text (any printable character, {allowed}), found "
                f"{describe_char(ch)} at character {i + 1} of {_describe(text)}",
            )
        return text

    def identifier_problem(self, path: str, what: str, value: str, problem: str | None,
                           hint: str = "") -> None:
        """Raise the located error for a name that :mod:`regfb_codegen.core.reserved` refuses."""
        if problem is not None:
            raise self.error(path, f"cannot use {what}'{value}': it {problem}{hint}")


# ----------------------------------------------------------------------------- sections
_TOP_REQUIRED = (
    "name",
    "robot",
    "task",
    "potential",
    "regions",
    "trajectory",
    "controller",
    "adaptation",
    "simulation",
)
_TOP_OPTIONAL = ("description", "codegen")

_REACHING_KEYS: dict[str, tuple[str, ...]] = {
    "joint": ("kind", "joint", "center", "half_width", "k_r"),
    "superellipse": ("kind", "center", "semi_axes", "order", "k_r"),
    "box": ("kind", "center", "lower", "upper", "k_r"),
    "expression": ("kind", "expression", "k_r"),
    "matched": ("kind", "from", "margin", "k_r"),
}
#: optional keys of a matched r-region (Remark 2, regfb_codegen.symbolic.matching)
_MATCHED_OPTIONAL = ("shape", "order", "level")


class _Builder:
    """Builds the :class:`Spec` section by section from the plain YAML data."""

    def __init__(self, data: Any, chk: _Checker) -> None:
        self.data = data
        self.c = chk
        self.n = 0
        self.dim_r = 0
        self.dim_x = 0
        self.why_r = ""
        self.why_x = ""
        self.r_kind = "joint"
        self.robot_kind = "planar"
        self.m = 1
        self.task_vars: tuple[TaskVariable, TaskVariable] | None = None
        self.robot_obj: Robot | None = None
        self.desired_listed = False
        self.periods: list[tuple[str, float]] = []  # (key path, trajectory period)

    # -- top level ------------------------------------------------------------------------
    def build(self) -> dict[str, Any]:
        c = self.c
        top = c.mapping(self.data, "", _TOP_REQUIRED, _TOP_OPTIONAL, " of the spec sections")
        name = c.string(top["name"], "name", "a name (a string)")
        if len(name) > MAX_NAME or not NAME_RE.fullmatch(name):
            raise c.error(
                "name",
                "expected a name of letters, digits, '_', '.' and '-' that does not start with "
                f"'.' or '-' (at most {MAX_NAME} characters; it becomes a folder name), found "
                f"{_describe(name)}",
            )
        c.identifier_problem("name", "", name, name_problem(name))
        description = top.get("description", "")
        if description is None:
            description = ""
        description = c.text(description, "description", lines=True).strip()

        robot = self.robot(top["robot"])
        r, x = self.task(top["task"])
        N = c.integer(
            c.mapping(top["potential"], "potential", ("order",))["order"],
            "potential.order",
            "order",
            even=True,
            ge=2,
            cap=MAX_ORDER,
        )
        reaching, desired = self.regions(top["regions"])
        trajectories = self.trajectories(top["trajectory"], [d[2] for d in desired])
        features = tuple(
            Feature(external=d[0], internal=d[1], task=d[2], trajectory=tr)
            for d, tr in zip(desired, trajectories, strict=True)
        )
        reaching, matched = self.resolve_matched(reaching, robot, r, x, features)
        controller = self.controller(top["controller"])
        adaptation = self.adaptation(top["adaptation"])
        simulation = self.simulation(top["simulation"], robot)
        codegen = self.codegen(top.get("codegen", {}), name)
        return dict(
            name=name,
            description=description,
            robot=robot,
            r=r,
            x=x,
            reaching=reaching,
            features=features,
            N=N,
            controller=controller,
            adaptation=adaptation,
            simulation=simulation,
            codegen=codegen,
            matched=matched,
        )

    def resolve_matched(
        self, reaching: Sequence[Any], robot: Robot, r: TaskVariable, x: TaskVariable,
        features: Sequence[Feature],
    ) -> tuple[tuple[ReachingRegion, ...], tuple[MatchedRegion, ...]]:
        """Replace every ``kind: matched`` entry by the region derived from its x-region
        (:func:`regfb_codegen.symbolic.matching.resolve_match`); errors name the entry's keys."""
        out: list[ReachingRegion] = []
        records: list[MatchedRegion] = []
        for reg in reaching:
            if isinstance(reg, MatchRequest):
                region, rec = resolve_match(reg, robot, r, x, features, self.desired_listed,
                                            self.c.error)
                out.append(region)
                records.append(rec)
            else:
                out.append(reg)
        return tuple(out), tuple(records)

    # -- robot ----------------------------------------------------------------------------
    def robot(self, value: Any) -> Robot:
        c = self.c
        kind0 = value.get("kind") if isinstance(value, dict) else None
        optional = ("base",) if kind0 == "dh" else ()
        m = c.mapping(value, "robot", ("kind", "links", "gravity"), (*optional, "torque_limits"))
        kind = c.choice(m["kind"], "robot.kind", ("planar", "dh"))
        self.robot_kind = kind
        links_raw = c.list_(m["links"], "robot.links", what="link mappings", min_length=1)
        c.at_most("robot.links", len(links_raw), MAX_LINKS, "links")
        if kind == "dh":
            dh_links = tuple(self._dh_link(item, f"robot.links[{i}]")
                             for i, item in enumerate(links_raw))
            gravity = c.vector(m["gravity"], "robot.gravity", "gravity", length=3,
                               why=" (x, y and z in the world frame)")
            base = (0.0,) * 6
            if "base" in m:
                bm = c.mapping(m["base"], "robot.base", (), ("xyz", "rpy"),
                               " (the pose of DH frame 0 in the world frame)")
                xyz = (c.vector(bm["xyz"], "robot.base.xyz", "xyz", length=3,
                                why=" (the origin of frame 0 in the world frame)")
                       if "xyz" in bm else (0.0,) * 3)
                rpy = (c.vector(bm["rpy"], "robot.base.rpy", "rpy", length=3,
                                why=" (roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll))")
                       if "rpy" in bm else (0.0,) * 3)
                base = (*xyz, *rpy)
            self.n = len(dh_links)
            return Robot(kind="dh", links=dh_links, gravity=gravity, base=base,
                         torque_limits=self._torque_limits(m))
        links = []
        for i, item in enumerate(links_raw):
            p = f"robot.links[{i}]"
            lm = c.mapping(item, p, ("length", "mass", "com", "inertia"), what=" (a link)")
            links.append(
                Link(
                    length=c.number(lm["length"], f"{p}.length", "length", gt=0),
                    mass=c.number(lm["mass"], f"{p}.mass", "mass", gt=0),
                    com=self._pair(lm["com"], f"{p}.com", "com"),
                    inertia=c.number(lm["inertia"], f"{p}.inertia", "inertia", gt=0),
                )
            )
        gravity = self._pair(m["gravity"], "robot.gravity", "gravity")
        self.n = len(links)
        return Robot(kind=kind, links=tuple(links), gravity=gravity,  # type: ignore[arg-type]
                     torque_limits=self._torque_limits(m))

    def _torque_limits(self, m: dict[str, Any]) -> tuple[float, ...] | None:
        """``robot.torque_limits``: one actuator limit [N m] per joint, each > 0 (optional)."""
        if "torque_limits" not in m:
            return None
        return self.c.vector(m["torque_limits"], "robot.torque_limits", "torque_limits",
                             length=self.n, gt=0,
                             why=f" (one torque limit [N m] per joint: {self.n} joints)")

    def _dh_link(self, value: Any, p: str) -> DHLink:
        c = self.c
        lm = c.mapping(value, p, ("a", "alpha", "d", "mass", "com", "inertia"),
                       ("theta_offset", "joint"), what=" (a DH link)")
        joint: Any = c.choice(lm.get("joint", "revolute"), f"{p}.joint", ("revolute", "prismatic"))
        mass, com, inertia = self._inertial3(lm, p)
        return DHLink(
            a=c.number(lm["a"], f"{p}.a", "a"),
            alpha=c.number(lm["alpha"], f"{p}.alpha", "alpha"),
            d=c.number(lm["d"], f"{p}.d", "d"),
            theta_offset=c.number(lm.get("theta_offset", 0.0), f"{p}.theta_offset",
                                  "theta_offset"),
            joint=joint, mass=mass, com=com, inertia=inertia,
        )

    def _inertial3(self, lm: dict[str, Any], p: str) -> tuple[
            float, tuple[float, float, float], tuple[float, float, float, float, float, float]]:
        """Mass, 3-D COM and the 6 inertia entries of a spatial link, the tensor checked to be
        positive definite and to satisfy the triangle inequalities of a rigid body."""
        c = self.c
        mass = c.number(lm["mass"], f"{p}.mass", "mass", gt=0)
        v = c.vector(lm["com"], f"{p}.com", "com", length=3, why=" (x, y, z in the link frame)")
        com = (v[0], v[1], v[2])
        iv = c.vector(lm["inertia"], f"{p}.inertia", "inertia", length=6,
                      why=" (Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the centre of mass, link frame)")
        ixx, iyy, izz, ixy, ixz, iyz = iv
        ten = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        eig = np.linalg.eigvalsh(ten)
        tol = 1e-12 * max(1.0, float(np.abs(eig).max()))
        if eig.min() <= 0 or eig[0] + eig[1] < eig[2] - tol:
            raise c.error(
                f"{p}.inertia",
                "expected the inertia tensor of a rigid body (positive definite, principal "
                "moments satisfying the triangle inequality), found principal moments "
                + ", ".join(_fmt(float(e)) for e in eig),
            )
        return mass, com, (ixx, iyy, izz, ixy, ixz, iyz)

    def _pair(self, value: Any, path: str, name: str) -> tuple[float, float]:
        v = self.c.vector(value, path, name, length=2, why=" (x and y in the plane)")
        return (v[0], v[1])

    # -- task variables -------------------------------------------------------------------
    def task(self, value: Any) -> tuple[TaskVariable, TaskVariable]:
        c = self.c
        m = c.mapping(value, "task", ("r", "x"))
        spatial = self.robot_kind == "dh"
        dim_p = 3 if spatial else 2
        out = []
        for sym in ("r", "x"):
            p = f"task.{sym}"
            tm = c.mapping(m[sym], p, ("kind",), ("tool", "link", "points", "camera"),
                           f" (task variable {sym})")
            kind = c.choice(tm["kind"], f"{p}.kind", ("joint", "cartesian", "image"))
            for key in ("tool", "link", "points", "camera"):
                if key in tm and kind == "joint":
                    raise c.error(
                        f"{p}.{key}",
                        f"'{key}' is only used with kind 'cartesian' or 'image', found kind "
                        "'joint'",
                    )
            if "camera" in tm and kind != "image":
                raise c.error(f"{p}.camera",
                              f"a camera is only used with kind 'image', found kind '{kind}'")
            if kind == "image" and "camera" not in tm:
                raise c.error(f"{p}.camera", f"missing key 'camera' in '{p}' (kind 'image' "
                              "needs a camera model: affine or pinhole)")
            points: list[FeaturePoint] = []
            if "points" in tm:
                for key in ("tool", "link"):
                    if key in tm:
                        raise c.error(f"{p}.{key}", f"give either '{key}' or 'points' (a list "
                                      "of {link, tool} per feature point), not both")
                items = c.list_(tm["points"], f"{p}.points", what="feature points",
                                min_length=1, why=" ({link, tool} mappings)")
                c.at_most(f"{p}.points", len(items), MAX_FEATURE_POINTS, "feature points")
                if sym == "r" and len(items) != 1:
                    raise c.error(f"{p}.points", "expected exactly one point for r (the "
                                  f"reaching variable is one point), found {len(items)}")
                for i, item in enumerate(items):
                    pp = f"{p}.points[{i}]"
                    pm = c.mapping(item, pp, (), ("link", "tool"), " (a feature point)")
                    points.append(self._point(pm, pp, dim_p))
            elif kind != "joint":
                points.append(self._point(tm, p, dim_p))
            camera = self.camera(tm["camera"], f"{p}.camera") if "camera" in tm else None
            if camera is not None and camera.model == "affine" and spatial:
                raise c.error(f"{p}.camera.model", "the affine camera looks down on a planar "
                              "robot; use model 'pinhole' for a DH robot")
            out.append(TaskVariable(kind=kind, points=tuple(points),  # type: ignore[arg-type]
                                    camera=camera))
        r, x = out
        self.task_vars = (r, x)
        self.r_kind = r.kind
        self.m = len(x.points) if x.kind != "joint" else 1
        dims = {"joint": self.n, "cartesian": dim_p, "image": 2}
        self.dim_r = dims[r.kind] * (len(r.points) if r.kind != "joint" else 1)
        self.dim_x = dims[x.kind]  # per feature point
        what = {"joint": f"r = q: {self.n} joints",
                "cartesian": "kind 'cartesian' is " + ("a 3-D point (DH robot)" if spatial
                                                       else "a point in the plane"),
                "image": "kind 'image' is the 2 image coordinates of a point"}
        self.why_r = f" (one per component of r: {what[r.kind]})"
        self.why_x = (f" (one per component of x: {what[x.kind]})".replace("r = q", "x = q")
                      if self.m == 1 else
                      f" (one per component of a feature point of x: {what[x.kind]})")
        return r, x

    def _point(self, pm: dict[str, Any], p: str, dim_p: int) -> FeaturePoint:
        c = self.c
        link = c.integer(pm.get("link", self.n), f"{p}.link", "link", ge=1, le=self.n)
        tool: tuple[float, ...] = (0.0,) * dim_p
        if "tool" in pm:
            if dim_p == 3:
                tool = c.vector(pm["tool"], f"{p}.tool", "tool", length=3,
                                why=" (x, y, z in the DH frame of the link; default the last DH frame)")
            else:
                tool = self._pair(pm["tool"], f"{p}.tool", "tool")
        return FeaturePoint(link=link, tool=tool)

    def camera(self, value: Any, p: str) -> Camera:
        c = self.c
        model0 = value.get("model") if isinstance(value, dict) else None
        keys = {"affine": ("scale", "rotation", "offset"),
                "pinhole": ("focal", "principal", "position", "rpy")}
        opt = keys.get(model0, keys["affine"] + keys["pinhole"]) + ("units",)
        m = c.mapping(value, p, ("model",), opt, " (a camera model)")
        model: Any = c.choice(m["model"], f"{p}.model", ("affine", "pinhole"))
        units = c.text(m.get("units", "px" if model == "pinhole" else ""), f"{p}.units",
                       lines=False)
        if model == "affine":
            scale = self._pair2(m.get("scale", [1, 1]), f"{p}.scale", "scale",
                                " (image units per metre along each image axis)")
            for k in range(2):
                if scale[k] == 0:
                    raise c.error(f"{p}.scale[{k}]", "expected a non-zero scale (image units "
                                  "per metre), found 0")
            return Camera(model="affine", scale=scale,
                          rotation=c.number(m.get("rotation", 0.0), f"{p}.rotation", "rotation"),
                          offset=self._pair2(m.get("offset", [0, 0]), f"{p}.offset", "offset",
                                             " (image coordinates of the world origin)"),
                          units=units)
        if "focal" not in m:
            raise c.error(f"{p}.focal", f"missing key 'focal' in '{p}' (f_x, f_y in pixels)")
        focal = c.vector(m["focal"], f"{p}.focal", "focal", length=2, gt=0,
                         why=" (f_x, f_y in pixels)")
        principal = self._pair2(m.get("principal", [0, 0]), f"{p}.principal", "principal",
                                " (c_x, c_y in pixels)")
        position = (c.vector(m["position"], f"{p}.position", "position", length=3,
                             why=" (camera origin in the world frame, m)")
                    if "position" in m else (0.0, 0.0, 0.0))
        rpy = (c.vector(m["rpy"], f"{p}.rpy", "rpy", length=3,
                        why=" (roll, pitch, yaw of the camera frame; optical axis = camera z)")
               if "rpy" in m else (0.0, 0.0, 0.0))
        return Camera(model="pinhole", focal=(focal[0], focal[1]), principal=principal,
                      position=(position[0], position[1], position[2]),
                      rpy=(rpy[0], rpy[1], rpy[2]), units=units)

    def _pair2(self, value: Any, path: str, name: str, why: str) -> tuple[float, float]:
        v = self.c.vector(value, path, name, length=2, why=why)
        return (v[0], v[1])

    # -- regions --------------------------------------------------------------------------
    def regions(
        self, value: Any
    ) -> tuple[
        tuple[ReachingRegion, ...],
        list[tuple[DesiredExternal, tuple[DesiredInternal, ...], TaskRegion]],
    ]:
        c = self.c
        m = c.mapping(value, "regions", ("reaching", "desired"))
        rm = c.mapping(m["reaching"], "regions.reaching", ("external",), ("internal",))
        reaching: list[ReachingRegion] = []
        for side in ("external", "internal"):
            p = f"regions.reaching.{side}"
            items = c.list_(rm.get(side, []), p, what=f"{side} regions in r")
            c.at_most(p, len(reaching) + len(items), MAX_REGIONS,
                      "r-regions (external and internal together)")
            for i, item in enumerate(items):
                reaching.append(self.reaching_region(item, f"{p}[{i}]", side))

        raw = m["desired"]
        self.desired_listed = isinstance(raw, list)
        if isinstance(raw, list):
            items = c.list_(raw, "regions.desired", what="feature-point mappings",
                            length=self.m, why=f" (one per feature point of x: {self.m})")
            paths = [f"regions.desired[{i}]" for i in range(len(items))]
        else:
            if self.m != 1:
                raise c.error("regions.desired", f"expected a list of {self.m} mappings (one "
                              f"per feature point of x), found {_describe(raw)}")
            items, paths = [raw], ["regions.desired"]
        desired = [self.feature_regions(item, pd) for item, pd in zip(items, paths, strict=True)]
        return tuple(reaching), desired

    def feature_regions(
        self, value: Any, pd: str
    ) -> tuple[DesiredExternal, tuple[DesiredInternal, ...], TaskRegion]:
        c = self.c
        dm = c.mapping(value, pd, ("external", "task"), ("internal",),
                       " (the x-regions of a feature point)")
        ext_items = c.list_(
            dm["external"],
            f"{pd}.external",
            what="external x-region",
            length=1,
            why=" (exactly one per feature point; for several feature points list them in "
            "task.x.points and make regions.desired a list, one mapping per point)",
        )
        external = self.desired_external(ext_items[0], f"{pd}.external[0]")
        int_items = c.list_(dm.get("internal", []), f"{pd}.internal", what="internal x-regions")
        c.at_most(f"{pd}.internal", len(int_items), MAX_REGIONS,
                  "internal x-regions per feature point")
        internal = tuple(
            self.desired_internal(item, f"{pd}.internal[{j}]") for j, item in enumerate(int_items)
        )
        task = self.task_region(dm["task"], f"{pd}.task")
        return external, internal, task

    def reaching_region(self, value: Any, p: str, side: str) -> ReachingRegion:
        c = self.c
        if not isinstance(value, dict):
            raise c.error(p, f"expected a mapping (a region in r), found {_describe(value)}")
        if "kind" not in value:
            raise c.error(
                f"{p}.kind",
                f"missing key 'kind' in '{p}' (one of {', '.join(_REACHING_KEYS)})",
            )
        kind = c.choice(value["kind"], f"{p}.kind", tuple(_REACHING_KEYS))
        if kind == "matched":
            return self.matched_region(value, p, side)  # type: ignore[return-value]
        m = c.mapping(value, p, _REACHING_KEYS[kind], what=f" (a {kind} region)")
        if kind == "box" and side != "external":
            raise c.error(
                f"{p}.kind",
                "a box region (Eq. 15) can only be external; found it in the internal list",
            )
        k_r = c.number(m["k_r"], f"{p}.k_r", "k_r", gt=0)
        s: Any = side
        if kind == "joint":
            if self.r_kind != "joint":
                raise c.error(
                    f"{p}.kind",
                    "a joint region needs task.r.kind 'joint' (r = q), found task.r.kind "
                    f"'{self.r_kind}'",
                )
            return JointRegion(
                side=s,
                k_r=k_r,
                joint=c.integer(m["joint"], f"{p}.joint", "joint", ge=1, le=self.n),
                center=c.number(m["center"], f"{p}.center", "center"),
                half_width=c.number(m["half_width"], f"{p}.half_width", "half_width", gt=0),
            )
        if kind == "superellipse":
            return SuperellipseRegion(
                side=s,
                k_r=k_r,
                center=c.vector(
                    m["center"], f"{p}.center", "center", length=self.dim_r, why=self.why_r
                ),
                semi_axes=c.vector(
                    m["semi_axes"],
                    f"{p}.semi_axes",
                    "semi_axes",
                    length=self.dim_r,
                    why=self.why_r,
                    gt=0,
                ),
                order=c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER),
            )
        if kind == "box":
            center = c.vector(
                m["center"], f"{p}.center", "center", length=self.dim_r, why=self.why_r
            )
            lower = c.vector(m["lower"], f"{p}.lower", "lower", length=self.dim_r, why=self.why_r)
            upper = c.vector(m["upper"], f"{p}.upper", "upper", length=self.dim_r, why=self.why_r)
            for k in range(self.dim_r):
                if not lower[k] < center[k]:
                    raise c.error(
                        f"{p}.lower[{k}]",
                        f"expected lower[{k}] < center[{k}] = {_fmt(center[k])}, found "
                        f"{_fmt(lower[k])}",
                    )
                if not center[k] < upper[k]:
                    raise c.error(
                        f"{p}.upper[{k}]",
                        f"expected upper[{k}] > center[{k}] = {_fmt(center[k])}, found "
                        f"{_fmt(upper[k])}",
                    )
            return BoxRegion(side="external", k_r=k_r, center=center, lower=lower, upper=upper)
        # expression
        allowed = [f"r{k + 1}" for k in range(self.dim_r)]
        if self.r_kind == "joint":
            allowed += [f"q{k + 1}" for k in range(self.n)]
        text = m["expression"]
        if isinstance(text, bool) or not isinstance(text, (str, int, float)):
            raise c.error(
                f"{p}.expression",
                f"expected an expression of {', '.join(allowed)} (a string), found "
                f"{_describe(text)}",
            )
        try:
            expr = parse_expression(str(text), allowed)
        except ExpressionError as exc:
            raise c.expr_error(f"{p}.expression", exc) from None
        return ExpressionRegion(side=s, k_r=k_r, expression=expr.text)

    def matched_region(self, value: dict[str, Any], p: str, side: str) -> MatchRequest:
        """``kind: matched`` (Remark 2): parsed here, resolved once the x-regions are known."""
        c = self.c
        m = c.mapping(value, p, _REACHING_KEYS["matched"], _MATCHED_OPTIONAL,
                      what=" (a matched region)")
        k_r = c.number(m["k_r"], f"{p}.k_r", "k_r", gt=0)
        src = m["from"]
        if not isinstance(src, str):
            raise c.error(f"{p}.from", "expected the key path of an x-region of this spec "
                          f"(e.g. regions.desired.{side}[0]), found {_describe(src)}")
        raw = m["margin"]
        mp = f"{p}.margin"
        if isinstance(raw, dict):
            mm = c.mapping(raw, mp, (), ("relative", "absolute"),
                           " (the overlap margin: relative or absolute)")
            if len(mm) != 1:
                raise c.error(mp, "expected a number (relative margin) or a mapping with "
                              f"exactly one of 'relative', 'absolute', found {_describe(raw)}")
            (which, val), = mm.items()
            margin = c.number(val, f"{mp}.{which}", which, gt=0)
            absolute = which == "absolute"
        else:
            margin = c.number(raw, mp, "margin", gt=0)
            absolute = False
        joint = self.r_kind == "joint"
        shapes = ("joint",) if joint else (("superellipse",) if side == "internal"
                                           else ("box", "superellipse"))
        shape = None
        if "shape" in m:
            shape = c.choice(m["shape"], f"{p}.shape", ("joint", "box", "superellipse"))
            if shape not in shapes:
                why = ("task.r.kind 'joint' gives a band of one joint" if joint else
                       "a box region (Eq. 15) can only be external" if shape == "box" else
                       "a joint band needs task.r.kind 'joint'")
                raise c.error(f"{p}.shape", f"expected one of {', '.join(repr(v) for v in shapes)}"
                              f" ({why}), found '{shape}'")
        order = None
        if "order" in m:
            eff = shape or shapes[0]
            if eff != "superellipse":
                raise c.error(f"{p}.order", f"'order' is only used with shape 'superellipse', "
                              f"found shape '{eff}'")
            order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER)
        level = c.choice(m.get("level", "region"), f"{p}.level", ("region", "reference"))
        return MatchRequest(key=p, side=side, k_r=k_r, source=src, margin=margin,
                            absolute=absolute, shape=shape, order=order, level=level)

    def _weight(self, value: Any, p: str, name: str) -> Weight:
        c = self.c
        m = c.mapping(
            value, p, ("semi_axes", "kappa"), ("beyond_reference_region",),
            what=" (a weight-factor region)",
        )
        beyond = m.get("beyond_reference_region", False)
        if not isinstance(beyond, bool):
            raise c.error(
                f"{p}.beyond_reference_region", f"expected true or false, found {_describe(beyond)}"
            )
        return Weight(
            semi_axes=c.vector(
                m["semi_axes"], f"{p}.semi_axes", name, length=self.dim_x, why=self.why_x, gt=0
            ),
            kappa=c.number(m["kappa"], f"{p}.kappa", "kappa", gt=0, lt=1),
            beyond_reference_region=beyond,
        )

    def desired_external(self, value: Any, p: str) -> DesiredExternal:
        c = self.c
        m = c.mapping(
            value,
            p,
            ("center", "semi_axes", "order", "kappa", "k_x", "weight"),
            what=" (an external x-region)",
        )
        center = c.vector(m["center"], f"{p}.center", "center", length=self.dim_x, why=self.why_x)
        a = c.vector(
            m["semi_axes"], f"{p}.semi_axes", "semi_axes", length=self.dim_x, why=self.why_x, gt=0
        )
        order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER)
        kappa = c.number(m["kappa"], f"{p}.kappa", "kappa", gt=0, lt=1)
        k_x = c.number(m["k_x"], f"{p}.k_x", "k_x", gt=0)
        weight = self._weight(m["weight"], f"{p}.weight", "semi_axes")
        for k in range(self.dim_x):  # Eq. (47) / App. A: weight region inside reference region
            bound = kappa * a[k]
            if weight.semi_axes[k] > bound * (1 + _CONTAIN_RTOL) and not weight.beyond_reference_region:
                raise c.error(
                    f"{p}.weight.semi_axes[{k}]",
                    f"expected semi_axes[{k}] <= kappa * a[{k}] = {_fmt(bound)} (the weight "
                    "region must lie inside the reference region for Eq. 47), found "
                    f"{_fmt(weight.semi_axes[k])}; set weight.beyond_reference_region: true to "
                    "accept it deliberately",
                )
        return DesiredExternal(
            center=center, semi_axes=a, order=order, kappa=kappa, k_x=k_x, weight=weight
        )

    def desired_internal(self, value: Any, p: str) -> DesiredInternal:
        c = self.c
        m = c.mapping(
            value,
            p,
            ("center", "semi_axes", "order", "kappa", "k_x", "k_c", "weight"),
            what=" (an internal x-region)",
        )
        center = c.vector(m["center"], f"{p}.center", "center", length=self.dim_x, why=self.why_x)
        b = c.vector(
            m["semi_axes"], f"{p}.semi_axes", "semi_axes", length=self.dim_x, why=self.why_x, gt=0
        )
        order = c.integer(m["order"], f"{p}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER)
        kappa = c.number(m["kappa"], f"{p}.kappa", "kappa", gt=1)
        k_x = c.number(m["k_x"], f"{p}.k_x", "k_x", gt=0)
        k_c = c.number(m["k_c"], f"{p}.k_c", "k_c", ge=0)
        weight = self._weight(m["weight"], f"{p}.weight", "semi_axes")
        for k in range(self.dim_x):  # Eq. (47): kappa_w d >= kappa_I b
            need = kappa * b[k]
            have = weight.kappa * weight.semi_axes[k]
            if have < need * (1 - _CONTAIN_RTOL) and not weight.beyond_reference_region:
                raise c.error(
                    f"{p}.weight.semi_axes[{k}]",
                    f"expected weight kappa * semi_axes[{k}] >= kappa * b[{k}] = {_fmt(need)} "
                    "(the reference region must lie inside the weight region's w = 0 part for "
                    f"Eq. 47), found {_fmt(weight.kappa)} * {_fmt(weight.semi_axes[k])} = "
                    f"{_fmt(have)}; set weight.beyond_reference_region: true to accept it "
                    "deliberately",
                )
        return DesiredInternal(
            center=center, semi_axes=b, order=order, kappa=kappa, k_x=k_x, k_c=k_c, weight=weight
        )

    def task_region(self, value: Any, p: str) -> TaskRegion:
        c = self.c
        m = c.mapping(value, p, ("lower", "upper", "k_T"), what=" (the task-oriented region)")
        lower = c.vector(m["lower"], f"{p}.lower", "lower", length=self.dim_x, why=self.why_x)
        upper = c.vector(m["upper"], f"{p}.upper", "upper", length=self.dim_x, why=self.why_x)
        for k in range(self.dim_x):
            if not lower[k] < upper[k]:
                raise c.error(
                    f"{p}.lower[{k}]",
                    f"expected lower[{k}] < upper[{k}] = {_fmt(upper[k])} (a non-degenerate "
                    f"task region), found {_fmt(lower[k])}",
                )
        k_T = c.number(m["k_T"], f"{p}.k_T", "k_T", gt=0)
        return TaskRegion(lower=lower, upper=upper, k_T=k_T)

    # -- trajectory -----------------------------------------------------------------------
    def trajectories(self, value: Any, tasks: list[TaskRegion]) -> list[Trajectory]:
        """``trajectory``: one mapping (one feature point) or a list, one per feature point."""
        c = self.c
        if isinstance(value, list):
            items = c.list_(value, "trajectory", what="trajectory mappings", length=self.m,
                            why=f" (one per feature point of x: {self.m})")
            first = self.trajectory(items[0], tasks[0], "trajectory[0]")
            return [first] + [self.trajectory(item, task, f"trajectory[{i}]", first.period)
                              for i, (item, task) in enumerate(zip(items, tasks, strict=True))
                              if i > 0]
        if self.m != 1:
            raise c.error("trajectory", f"expected a list of {self.m} trajectory mappings (one "
                          f"per feature point of x), found {_describe(value)}")
        return [self.trajectory(value, tasks[0], "trajectory")]

    def trajectory(self, value: Any, task: TaskRegion, tp: str = "trajectory",
                   common_period: float | None = None) -> Trajectory:
        """One trajectory mapping; ``common_period``: the period of point 0, with which a later
        point's x_v must repeat as well (the firmware evaluates t modulo it)."""
        c = self.c
        m = c.mapping(value, tp, ("constant", "varying", "period"))
        constant = c.vector(
            m["constant"], f"{tp}.constant", "constant", length=self.dim_x, why=self.why_x
        )
        items = c.list_(
            m["varying"],
            f"{tp}.varying",
            what="expressions of t",
            length=self.dim_x,
            why=self.why_x,
        )
        exprs = []
        for k, item in enumerate(items):
            p = f"{tp}.varying[{k}]"
            if isinstance(item, bool) or not isinstance(item, (str, int, float)):
                raise c.error(p, f"expected an expression of t (a string), found {_describe(item)}")
            if isinstance(item, float) and not math.isfinite(item):
                raise c.error(p, f"expected a finite number or an expression of t, found {item}")
            try:
                exprs.append(parse_expression(str(item), ("t",)))
            except ExpressionError as exc:
                raise c.expr_error(p, exc) from None
        period = c.number(m["period"], f"{tp}.period", "period", gt=0)
        self.periods.append((f"{tp}.period", period))

        # x_d = x_c + w x_v(t) with 0 <= w <= 1 (Eq. 49): both x_c and x_c + x_v(t) must lie
        # strictly inside the task region (then the whole segment does).
        lo, hi = task.lower, task.upper
        for k in range(self.dim_x):
            if not lo[k] < constant[k] < hi[k]:
                raise c.error(
                    f"{tp}.constant[{k}]",
                    f"expected lower[{k}] = {_fmt(lo[k])} < constant[{k}] < upper[{k}] = "
                    f"{_fmt(hi[k])} (x_d = x_c where w = 0 must lie inside the task region "
                    f"regions.desired.task), found {_fmt(constant[k])}",
                )
        for k, expr in enumerate(exprs):
            p = f"{tp}.varying[{k}]"
            for j in range(TRAJECTORY_SAMPLES):
                t = period * j / TRAJECTORY_SAMPLES
                try:
                    v = expr.evaluate({"t": t})
                except ExpressionError as exc:
                    raise c.expr_error(p, exc) from None
                xd = constant[k] + v
                if not math.isfinite(v):
                    raise c.error(p, f"expected a finite value, found {_fmt(v)} at t = {t:.6g} s")
                if not lo[k] < xd < hi[k]:
                    raise c.error(
                        p,
                        f"the desired trajectory leaves the task region: x_d[{k}](t) = "
                        f"{_fmt(constant[k])} + ({expr.text}) = {_fmt(xd)} at t = {t:.6g} s is "
                        f"not strictly between lower[{k}] = {_fmt(lo[k])} and upper[{k}] = "
                        f"{_fmt(hi[k])} (the task region)",
                    )
        # x_v must repeat with its period: the metrics use the last period of a run and the
        # firmware evaluates the law at t modulo the period (time resolution of long runs)
        scale = max(hi[k] - lo[k] for k in range(self.dim_x))
        checks = [(period, f"{tp}.period", "its period")]
        if common_period is not None and common_period != period:
            checks.append((common_period, f"{tp}.period",
                           f"the period of feature point 0, trajectory[0].period = "
                           f"{_fmt(common_period)} (every point's trajectory must repeat with it)"))
        for per, path, what in checks:
            for k, expr in enumerate(exprs):
                for j in range(TRAJECTORY_SAMPLES):
                    t = period * j / TRAJECTORY_SAMPLES
                    try:
                        a, b = expr.evaluate({"t": t}), expr.evaluate({"t": t + per})
                    except ExpressionError as exc:
                        raise c.expr_error(f"{tp}.varying[{k}]", exc) from None
                    if not abs(b - a) <= PERIODIC_TOLERANCE * scale:
                        raise c.error(
                            path,
                            f"the trajectory does not repeat with {what}: x_v[{k}](t) = "
                            f"{expr.text} is {_fmt(a)} at t = {t:.6g} s and {_fmt(b)} at "
                            f"t + {_fmt(per)} s (expected x_v(t + period) = x_v(t))",
                        )
        return Trajectory(constant=constant, varying=tuple(e.text for e in exprs), period=period)

    # -- controller, adaptation, simulation, codegen --------------------------------------
    def controller(self, value: Any) -> Controller:
        c = self.c
        m = c.mapping(value, "controller", ("k_p", "alpha_x", "alpha_r", "K_s"))
        return Controller(
            k_p=c.number(m["k_p"], "controller.k_p", "k_p", gt=0),
            alpha_x=c.number(m["alpha_x"], "controller.alpha_x", "alpha_x", gt=0),
            alpha_r=c.number(m["alpha_r"], "controller.alpha_r", "alpha_r", gt=0),
            K_s=c.vector(
                m["K_s"],
                "controller.K_s",
                "K_s",
                length=self.n,
                why=f" (the diagonal of K_s, one per joint: {self.n} joints)",
                gt=0,
            ),
        )

    def adaptation(self, value: Any) -> Adaptation:
        c = self.c
        m = c.mapping(value, "adaptation", ("L_d",), ("theta0",))
        L_d = c.vector(
            m["L_d"],
            "adaptation.L_d",
            "L_d",
            min_length=1,
            why=" (the diagonal of L_d, or one value for all)",
            gt=0,
        )
        raw = m.get("theta0", "nominal")
        theta0: tuple[float, ...] | None
        if isinstance(raw, list):
            theta0 = c.vector(raw, "adaptation.theta0", "theta0", min_length=1)
        elif raw == "nominal":
            theta0 = None
        else:
            hint = _did_you_mean(raw, ["nominal"]) if isinstance(raw, str) else ""
            raise c.error(
                "adaptation.theta0",
                f"expected 'nominal' or a list of numbers, found {_describe(raw)}"
                + (f" ({hint.strip()})" if hint else ""),
            )
        return Adaptation(L_d=L_d, theta0=theta0)

    def simulation(self, value: Any, robot: Robot) -> Simulation:  # noqa: C901
        c = self.c
        m = c.mapping(
            value,
            "simulation",
            ("q0", "duration", "rate_hz"),
            ("plant", "qd0", "rtol", "atol", "mode", "backend", "checks", "sensors"),
        )
        n = self.n
        why = f" (one per joint: {n} joints)"
        if "plant" in m:
            items = c.list_(m["plant"], "simulation.plant", what="plant links", length=n, why=why)
            plant = []
            for i, item in enumerate(items):
                p = f"simulation.plant[{i}]"
                pm = c.mapping(item, p, ("mass", "com", "inertia"), what=" (a plant link)")
                if robot.kind == "dh":
                    mass, com, inertia = self._inertial3(pm, p)
                    plant.append(PlantLink(mass=mass, com=com, inertia=inertia))
                    continue
                plant.append(
                    PlantLink(
                        mass=c.number(pm["mass"], f"{p}.mass", "mass", gt=0),
                        com=self._pair(pm["com"], f"{p}.com", "com"),
                        inertia=c.number(pm["inertia"], f"{p}.inertia", "inertia", gt=0),
                    )
                )
        else:
            plant = [PlantLink(mass=k.mass, com=k.com, inertia=k.inertia) for k in robot.links]
        q0 = c.vector(m["q0"], "simulation.q0", "q0", length=n, why=why)
        qd0 = (
            c.vector(m["qd0"], "simulation.qd0", "qd0", length=n, why=why)
            if "qd0" in m
            else (0.0,) * n
        )
        mode: Any = c.choice(m.get("mode", "sampled"), "simulation.mode", ("continuous", "sampled"))
        backend: Any = c.choice(
            m.get("backend", "c"), "simulation.backend", ("symbolic", "python", "c")
        )
        checks: list[tuple[str, float]] = []
        if "checks" in m:
            cm = c.mapping(m["checks"], "simulation.checks", (), CHECK_KEYS)
            for key in CHECK_KEYS:
                if key in cm:
                    checks.append((key, c.number(cm[key], f"simulation.checks.{key}", key)))
        sensors: dict[str, Sensor] = {}
        if "sensors" in m:
            sm = c.mapping(m["sensors"], "simulation.sensors", (), ("x", "r"),
                           " (sensor models of the task variables)")
            for sym in ("x", "r"):
                if sym in sm:
                    sensors[sym] = self.sensor(sm[sym], f"simulation.sensors.{sym}", sym)
        duration = c.number(m["duration"], "simulation.duration", "duration", gt=0)
        rate_hz = c.number(m["rate_hz"], "simulation.rate_hz", "rate_hz", gt=0)
        if not MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ:
            raise c.error("simulation.rate_hz", f"expected {_fmt(MIN_RATE_HZ)} <= rate_hz <= "
                          f"{_fmt(MAX_RATE_HZ)} Hz ({LIMITS_DOC}), found {_fmt(rate_hz)}")
        steps = duration * rate_hz
        if round(steps) < 1:
            raise c.error("simulation.duration", f"expected at least one control step, found "
                          f"duration x rate_hz = {_fmt(duration)} s x {_fmt(rate_hz)} Hz = "
                          f"{_fmt(steps)} steps")
        c.at_most("simulation.duration", steps, MAX_STEPS, "control steps",
                  f"duration x rate_hz = {_fmt(duration)} s x {_fmt(rate_hz)} Hz")
        for path, period in self.periods:
            c.at_most(path, period * rate_hz, MAX_STEPS, "control steps per trajectory period",
                      f"period x simulation.rate_hz = {_fmt(period)} s x {_fmt(rate_hz)} Hz")
        return Simulation(
            sensor_x=sensors.get("x"),
            sensor_r=sensors.get("r"),
            checks=tuple(checks),
            plant=tuple(plant),
            q0=q0,
            qd0=qd0,
            duration=duration,
            rate_hz=rate_hz,
            rtol=c.number(m.get("rtol", 1e-9), "simulation.rtol", "rtol", gt=0),
            atol=c.number(m.get("atol", 1e-11), "simulation.atol", "atol", gt=0),
            mode=mode,
            backend=backend,
        )

    def sensor(self, value: Any, p: str, sym: str) -> Sensor:
        c = self.c
        assert self.task_vars is not None
        tv = self.task_vars[0 if sym == "r" else 1]
        m = c.mapping(value, p, (), ("camera", "field_of_view", "occlusions", "visibility",
                                     "noise", "seed"), f" (the sensor of {sym})")
        if tv.kind == "joint" or (sym == "r" and tv.kind != "image"):
            need = "'image'" if sym == "r" else "'cartesian' or 'image'"
            raise c.error(p, f"a sensor model needs task.{sym}.kind {need} (a joint or Cartesian "
                          f"r is computed from the joint encoders), found '{tv.kind}'")
        camera = None
        if "camera" in m:
            if tv.kind != "image":
                raise c.error(f"{p}.camera", f"a true camera needs task.{sym}.kind 'image', "
                              f"found '{tv.kind}'")
            camera = self.camera(m["camera"], f"{p}.camera")
            assert tv.camera is not None
            if camera.model != tv.camera.model:
                raise c.error(f"{p}.camera.model", f"expected the model's camera type "
                              f"'{tv.camera.model}', found '{camera.model}'")
        dim = 2 if tv.kind == "image" else (3 if self.robot_kind == "dh" else 2)
        why = f" (one per coordinate of a point of {sym})"

        def region(v: Any, rp: str) -> SensorRegion:
            rm = c.mapping(v, rp, ("center", "semi_axes", "order"), (), " (a superellipse)")
            return SensorRegion(
                center=c.vector(rm["center"], f"{rp}.center", "center", length=dim, why=why),
                semi_axes=c.vector(rm["semi_axes"], f"{rp}.semi_axes", "semi_axes",
                                   length=dim, why=why, gt=0),
                order=c.integer(rm["order"], f"{rp}.order", "order", even=True, ge=2,
                          cap=MAX_ORDER),
            )

        fov = region(m["field_of_view"], f"{p}.field_of_view") if "field_of_view" in m else None
        occl = None
        if "occlusions" in m:
            items = c.list_(m["occlusions"], f"{p}.occlusions", what="superellipse mappings")
            c.at_most(f"{p}.occlusions", len(items), MAX_REGIONS, "occlusions")
            occl = tuple(region(it, f"{p}.occlusions[{i}]") for i, it in enumerate(items))
        vis = m.get("visibility", True)
        if not isinstance(vis, bool):
            raise c.error(f"{p}.visibility", f"expected true or false, found {_describe(vis)}")
        if sym == "r" and ("field_of_view" in m or "occlusions" in m):
            key = "field_of_view" if "field_of_view" in m else "occlusions"
            raise c.error(f"{p}.{key}", "the r sensor is always visible (r-feedback must exist "
                          "wherever x-feedback does not); remove this key")
        return Sensor(
            camera=camera, field_of_view=fov, occlusions=occl, visibility=vis and sym == "x",
            noise=c.number(m.get("noise", 0.0), f"{p}.noise", "noise", ge=0),
            seed=int(c.integer(m.get("seed", 0), f"{p}.seed", "seed", ge=0, cap=MAX_SEED)),
        )

    def codegen(self, value: Any, name: str) -> Codegen:
        c = self.c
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
                f"{_describe(prefix)}{origin}",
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


# ----------------------------------------------------------------------------- entry point
def _line_of_offset(text: str | bytes, offset: int) -> int:
    newline: Any = b"\n" if isinstance(text, bytes) else "\n"
    return text[:offset].count(newline) + 1


def load_spec(path: str | os.PathLike[str]) -> Spec:
    """Read, validate and return the spec in ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file. ``Spec.file`` is this path as given.

    Returns
    -------
    Spec
        The validated, frozen spec; ``Spec.lines`` maps key paths to 1-based lines and
        ``Spec.sha256`` is the SHA-256 of the file's bytes.

    Raises
    ------
    SpecError
        For the first problem found: an unreadable file, invalid YAML, a missing, unknown or
        duplicate key, a wrong type, a non-finite number, a list of the wrong length, a bad
        expression (:class:`~regfb_codegen.errors.ExpressionError`) or a violated constraint.
        The error carries ``file``, ``line`` and ``key``.
    """
    file = os.fspath(path)
    try:
        with open(file, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise SpecError(f"cannot read the spec file: {exc.strerror or exc}", file=file) from None
    if len(raw) > MAX_FILE_BYTES:
        raise SpecError(f"the spec file is larger than {MAX_FILE_BYTES} bytes", file=file)
    sha256 = hashlib.sha256(raw).hexdigest()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SpecError(
            f"expected UTF-8 text, found the byte 0x{raw[exc.start]:02x}",
            file=file,
            line=_line_of_offset(raw, exc.start),
        ) from None

    loader: _LineLoader | None = None
    try:
        loader = _LineLoader(text, file)
        data = loader.build()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        detail = exc.problem or exc.context or "syntax error"
        context = f" ({exc.context})" if exc.context and exc.problem else ""
        raise SpecError(
            f"invalid YAML: {detail}{context}",
            file=file,
            line=mark.line + 1 if mark is not None else None,
        ) from None
    except yaml.reader.ReaderError as exc:
        raise SpecError(
            f"invalid YAML: {exc.reason} (character 0x{exc.character:x})"
            if isinstance(exc.character, int)
            else f"invalid YAML: {exc.reason}",
            file=file,
            line=_line_of_offset(text, exc.position),
        ) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"invalid YAML: {exc}", file=file) from None
    except RecursionError:  # a structure that nests without mappings or lists (belt and braces)
        raise SpecError("the document is nested too deeply", file=file) from None
    finally:
        if loader is not None:
            loader.dispose()

    chk = _Checker(file, loader.lines, loader.root_line)
    if data is None:
        raise SpecError(
            "expected a mapping of the spec sections, found an empty document", file=file, line=1
        )
    fields = _Builder(data, chk).build()
    return Spec(**fields, file=file, sha256=sha256, lines=dict(loader.lines))
