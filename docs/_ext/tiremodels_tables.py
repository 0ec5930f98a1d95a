"""Sphinx directives that render tables straight from the code, so the pages cannot go stale.

``rig-summary``
    One row per rig of :data:`tiremodels.rigs.ALL_RIGS`: its fields with their defaults, the
    result class it produces and that result's tables.
``result-columns RESULT``
    The column schema (:class:`tiremodels.rigs.Column`: name, unit, meaning, required) of every
    table of one result class of :mod:`tiremodels.rigs`, e.g. ``StaticLoadResult``.
``supported-rigs``
    Which rigs every registered fidelity (:func:`tiremodels.model.registered_models`) runs, and
    for which it writes the field history (``field_rigs``).

The directives build docutils nodes directly, so they render the same from MyST and from
reStructuredText.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.application import Sphinx


def _cell(content: str | nodes.Node) -> nodes.entry:
    entry = nodes.entry()
    if isinstance(content, nodes.Node):
        entry += content
    else:
        entry += nodes.paragraph(text=content)
    return entry


def _mark(runs: bool, fields: bool) -> str:
    """A cell of the fidelity x rig matrix: runs it, and writes its fields (``fields=True``)."""
    if not runs:
        return "-"
    return "yes, with fields" if fields else "yes"


def _literal(text: str) -> nodes.paragraph:
    paragraph = nodes.paragraph()
    paragraph += nodes.literal(text=text)
    return paragraph


def _table(
    header: Sequence[str],
    rows: Sequence[Sequence[str | nodes.Node]],
    widths: Sequence[int],
    title: str | None = None,
) -> nodes.table:
    table = nodes.table(classes=["colwidths-given"])
    if title is not None:
        table += nodes.title(text=title)
    group = nodes.tgroup(cols=len(header))
    table += group
    for width in widths:
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    group += head
    head_row = nodes.row()
    for name in header:
        head_row += _cell(name)
    head += head_row
    body = nodes.tbody()
    group += body
    for values in rows:
        row = nodes.row()
        for value in values:
            row += _cell(value)
        body += row
    return table


def _field_text(field: dataclasses.Field[Any]) -> str:
    if field.default is not dataclasses.MISSING:
        return f"{field.name}={field.default!r}"
    if field.default_factory is not dataclasses.MISSING:
        return f"{field.name}={field.default_factory()!r}"
    return field.name


class RigSummary(Directive):
    """``rig-summary``: every rig, its fields, its result and the result's tables."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from tiremodels.rigs import ALL_RIGS, result_type_for

        rows: list[list[str | nodes.Node]] = []
        for rig in ALL_RIGS:
            result = result_type_for(rig)
            fields = ", ".join(_field_text(f) for f in dataclasses.fields(rig))
            optional = getattr(result, "optional_tables", ())
            tables = ", ".join(
                name + (" (optional)" if name in optional else "") for name in result.tables
            )
            rows.append([_literal(rig.__name__), fields, _literal(result.__name__), tables])
        return [_table(["rig", "fields", "result", "tables"], rows, [14, 50, 18, 18])]


class ResultColumns(Directive):
    """``result-columns RESULT``: the column schema of each table of one result class."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        import tiremodels.rigs as rigs

        name = self.arguments[0]
        result = getattr(rigs, name, None)
        if not (isinstance(result, type) and issubclass(result, rigs.RigResult)):
            raise self.error(f"{name!r} is not a result class of tiremodels.rigs")
        tables: list[nodes.Node] = []
        for table_name, schema in result.tables.items():
            rows: list[list[str | nodes.Node]] = [
                [_literal(c.name), c.unit, c.meaning, "yes" if c.required else "no"] for c in schema
            ]
            tables.append(
                _table(
                    ["column", "unit", "meaning", "required"],
                    rows,
                    [18, 8, 64, 10],
                    title=f"{name}.{table_name}",
                )
            )
        return tables


class SupportedRigs(Directive):
    """``supported-rigs``: a matrix of the registered fidelities against the rigs."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from tiremodels.model import registered_models
        from tiremodels.rigs import ALL_RIGS

        rows: list[list[str | nodes.Node]] = []
        for fidelity, cls in registered_models().items():
            marks: list[str | nodes.Node] = [
                _mark(
                    any(issubclass(rig, s) for s in cls.supported_rigs),
                    any(issubclass(rig, s) for s in cls.field_rigs),
                )
                for rig in ALL_RIGS
            ]
            rows.append([_literal(fidelity), _literal(cls.__name__), *marks])
        header = ["fidelity", "class", *(rig.__name__ for rig in ALL_RIGS)]
        widths = [12, 18, *([70 // len(ALL_RIGS)] * len(ALL_RIGS))]
        return [_table(header, rows, widths)]


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("rig-summary", RigSummary)
    app.add_directive("result-columns", ResultColumns)
    app.add_directive("supported-rigs", SupportedRigs)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
