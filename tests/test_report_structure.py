"""The reports package's own structure (issue 24 item 9): modules of one job, none over
:data:`MAX_LINES` lines, and every figure kind the report plans registered by kind."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from reports.figkinds import FIGURES, figure_kind

ROOT = Path(__file__).resolve().parents[1]
#: Lines a module of reports/ may have at most.
MAX_LINES = 600


@pytest.mark.parametrize(
    "path", sorted((ROOT / "reports").glob("*.py")), ids=lambda p: p.name
)  # fmt: skip
def test_no_reports_module_passes_the_line_limit(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.name} has {n} lines (at most {MAX_LINES}): split it by job"


def _planned_kinds() -> set[str]:
    """The ``kind`` of every ``FigJob(...)`` the reports package writes (4th argument or
    ``kind=``), as literals."""
    kinds = set()
    for path in (ROOT / "reports").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and getattr(node.func, "id", "") == "FigJob"):
                continue
            arg = next((k.value for k in node.keywords if k.arg == "kind"), None)
            arg = arg if arg is not None else (node.args[3] if len(node.args) > 3 else None)
            assert isinstance(arg, ast.Constant), f"{path.name}: a FigJob kind not a literal"
            kinds.add(arg.value)
    return kinds


def test_every_planned_figure_kind_is_registered():
    kinds = _planned_kinds()
    assert len(kinds) >= 10  # the scan found the planners
    assert kinds <= set(FIGURES), f"not registered: {sorted(kinds - set(FIGURES))}"


def test_a_kind_is_registered_once():
    with pytest.raises(ValueError, match="registered twice"):
        figure_kind("compare")(lambda payload, palette, load: None)


def test_an_unknown_kind_is_a_value_error():
    from reports.draw import figure_of

    with pytest.raises(ValueError, match="unknown figure kind 'nope'"):
        figure_of("nope", {})
