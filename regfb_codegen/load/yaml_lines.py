"""YAML with lines: a :class:`yaml.SafeLoader` that builds plain Python data and records the
1-based line of every mapping key and sequence item under its key path
(``regions.desired.external[0].kappa``, ``robot.links[1].mass``), so that every later error can
name the file, the line and the key (docs/spec.md, General rules and Limits).
"""

from __future__ import annotations

from typing import Any

import yaml

from regfb_codegen.core.escape import describe_char
from regfb_codegen.core.limits import LIMITS_DOC, MAX_ABS_NUMBER, MAX_YAML_NESTING, MAX_YAML_NODES
from regfb_codegen.errors import SpecError
from regfb_codegen.load.messages import describe

__all__ = ["LineLoader", "MAX_NODES", "MAX_NESTING", "line_of_offset", "parse"]

# The caps are in regfb_codegen.core.limits.
MAX_NODES = MAX_YAML_NODES
MAX_NESTING = MAX_YAML_NESTING

_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"
_MERGE_TAG = "tag:yaml.org,2002:merge"


class LineLoader(yaml.SafeLoader):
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
                        f"expected a string key, found {describe(key)}", key_node, path
                    )
                bad = next(((i, ch) for i, ch in enumerate(key)
                            if not (ch.isprintable() or ch == " ")), None)
                if bad is not None:  # a key shows up in key paths and messages
                    raise self._error(
                        f"expected a key of printable characters and spaces, found "
                        f"{describe(key)} with {describe_char(bad[1])} at character "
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


def line_of_offset(text: str | bytes, offset: int) -> int:
    """The 1-based line of character (or byte) ``offset`` of ``text``.

    Parameters
    ----------
    text : str or bytes
        The file's text or bytes.
    offset : int
        A 0-based offset into ``text``.

    Returns
    -------
    int
        The line holding that offset.
    """
    newline: Any = b"\n" if isinstance(text, bytes) else "\n"
    return text[:offset].count(newline) + 1


def parse(text: str, file: str) -> tuple[Any, dict[str, int], int]:
    """Parse the YAML document ``text`` into plain data with the line of every key path.

    Parameters
    ----------
    text : str
        The decoded file.
    file : str
        The file name that errors carry.

    Returns
    -------
    data : Any
        The document as plain Python data (``None`` for an empty document).
    lines : dict of str to int
        Key path -> 1-based line of every mapping key and list item.
    root_line : int
        The line where the document starts.

    Raises
    ------
    SpecError
        Invalid YAML (with its line where PyYAML knows it), an unsupported tag, a duplicate or
        non-string key, or a document past the caps of :mod:`regfb_codegen.core.limits`.
    """
    loader: LineLoader | None = None
    try:
        loader = LineLoader(text, file)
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
            line=line_of_offset(text, exc.position),
        ) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"invalid YAML: {exc}", file=file) from None
    except RecursionError:  # a structure that nests without mappings or lists (belt and braces)
        raise SpecError("the document is nested too deeply", file=file) from None
    finally:
        if loader is not None:
            loader.dispose()
    assert loader is not None
    return data, loader.lines, loader.root_line
