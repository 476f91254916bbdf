"""What a writer is: a name, ``applies(ctx)`` and ``render(ctx) -> {path: bytes}``.

:class:`Writer` is the interface of every module of :mod:`regfb_codegen.emit.writers`;
:func:`template_writer` makes one from :class:`TemplateRow` rows (a template of the top-level
``templates/`` folder, the path it fills, whether it applies), the way acados lists its
templates. The helpers here are what several writers print the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from regfb_codegen.core.escape import py_string
from regfb_codegen.emit.context import RenderContext
from regfb_codegen.emit.text import comment_hash, template_env

__all__ = [
    "Writer",
    "TemplateRow",
    "template_writer",
    "render_template",
    "always",
    "regfb_only",
    "py_header",
]


def always(ctx: RenderContext) -> bool:
    """Applies to every model.

    Parameters
    ----------
    ctx : RenderContext
        The model's context.

    Returns
    -------
    bool
        True.
    """
    return True


def regfb_only(ctx: RenderContext) -> bool:
    """Applies to models built by :func:`regfb_codegen.build` (firmware, golden vectors, targets).

    Parameters
    ----------
    ctx : RenderContext
        The model's context.

    Returns
    -------
    bool
        :attr:`RenderContext.is_regfb_model`.
    """
    return ctx.is_regfb_model


@dataclass(frozen=True)
class Writer:
    """One family of generated files.

    Attributes
    ----------
    name : str
        How the registry and the backends ask for it.
    applies : callable
        ``applies(ctx) -> bool``: whether the model gets these files.
    render : callable
        ``render(ctx) -> dict[str, bytes]``: relative POSIX path -> content, deterministic.
    folder : bool
        Whether the files belong in the generated folder (``False``: rendered on request only,
        e.g. the host simulation source the ``c`` backend compiles).
    """

    name: str
    applies: Callable[[RenderContext], bool]
    render: Callable[[RenderContext], dict[str, bytes]]
    folder: bool = True


@dataclass(frozen=True)
class TemplateRow:
    """A file that only fills a template with the C context (:attr:`RenderContext.c_context`).

    Attributes
    ----------
    template : str
        Template name in ``templates/``.
    path : str
        The file's path; ``{prefix}`` is replaced by ``codegen.prefix``.
    applies : callable
        ``applies(ctx) -> bool``.
    """

    template: str
    path: str
    applies: Callable[[RenderContext], bool] = always


def render_template(ctx: RenderContext, template: str, context: Mapping[str, Any]) -> bytes:
    """Fill a template (one jinja2 environment per context).

    Parameters
    ----------
    ctx : RenderContext
        Holds the environment.
    template : str
        Template name in ``templates/``.
    context : mapping
        The template's names.

    Returns
    -------
    bytes
        The file, UTF-8.
    """
    env = ctx.cached("template_env", template_env)
    return env.get_template(template).render(context).encode("utf-8")


def template_writer(name: str, rows: Sequence[TemplateRow], *, folder: bool = True) -> Writer:
    """A writer made of template rows: it applies when a row does and fills those rows.

    Parameters
    ----------
    name : str
        The writer's name.
    rows : sequence of TemplateRow
        Its files, in order.
    folder : bool, optional
        See :class:`Writer`.

    Returns
    -------
    Writer
        The writer.
    """
    table = tuple(rows)

    def applies(ctx: RenderContext) -> bool:
        return any(row.applies(ctx) for row in table)

    def render(ctx: RenderContext) -> dict[str, bytes]:
        return {row.path.format(prefix=ctx.prefix): render_template(ctx, row.template,
                                                                      ctx.c_context)
                for row in table if row.applies(ctx)}

    return Writer(name, applies, render, folder)


def py_header(ctx: RenderContext) -> dict[str, str]:
    """The names both generated Python modules print in their header.

    Parameters
    ----------
    ctx : RenderContext
        The model's context.

    Returns
    -------
    dict of str to str
        ``header_py``, ``spec_name``, ``spec_sha256`` and ``version`` (Python literals).
    """
    return {
        "header_py": comment_hash(ctx.header),
        "spec_name": py_string(ctx.spec_name),
        "spec_sha256": py_string(ctx.spec_sha256),
        "version": py_string(ctx.version),
    }
