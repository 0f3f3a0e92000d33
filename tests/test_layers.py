"""The package's layers import downward only (docs/architecture.md).

plants <- controllers <- study.core <- study.{loop, schemas} <- study.runs <- study.cli -> reports.
An upward import is how the core got tangled once (the loop importing the runner, the schema
running simulations); this test reads every module's imports, without importing it.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# module prefix -> prefixes it must not import (absolute names)
FORBIDDEN = {
    "plants": ("controllers", "study", "reports"),
    "controllers": ("study", "reports"),
    "study.core": (
        "study.loop",
        "study.schemas",
        "study.runs",
        "study.bench",
        "study.cli",
        "reports",
    ),  # fmt: skip
    "study.loop": ("study.schemas", "study.runs", "study.bench", "study.cli", "reports"),
    "study.schemas": ("study.runs", "study.bench", "study.cli", "reports"),
    "study.runs": ("study.bench", "study.cli", "reports"),
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """Absolute names of every import in the file (relative ones resolved), with line numbers."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[: len(up) - (node.level - 1)]
                base = ".".join([*up, base] if base else up)
            out += [
                (node.lineno, f"{base}.{a.name}" if a.name != "*" else base) for a in node.names
            ]
    return out


def _modules():
    for pkg in ("plants", "controllers", "study", "reports"):
        yield from sorted((ROOT / pkg).rglob("*.py"))


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_go_downward(path):
    name = _module_name(path)
    rules = [bad for pre, bad in FORBIDDEN.items() if name == pre or name.startswith(pre + ".")]
    if not rules:
        return
    bad = rules[-1]  # the most specific prefix (dict order: general before specific)
    wrong = [(ln, imp) for ln, imp in _imports(path) if imp.startswith(bad)]
    wrong = [
        (ln, imp) for ln, imp in wrong if any(imp == b or imp.startswith(b + ".") for b in bad)
    ]
    assert not wrong, f"{name} imports upward: " + ", ".join(f"{i} (line {ln})" for ln, i in wrong)


def test_only_the_cli_ties_study_to_reports():
    for path in (ROOT / "study").rglob("*.py"):
        if path.name == "cli.py":
            continue
        wrong = [imp for _, imp in _imports(path) if imp == "reports" or imp.startswith("reports.")]
        assert not wrong, f"{path.relative_to(ROOT)} imports {wrong}"


_IMPORT_ALONE = r"""
import importlib, os, sys
names = sys.argv[1:]
failed, running = [], {}
width = max(1, os.cpu_count() or 1)  # children at once: each imports one module, alone
for name in names + [None] * width:
    if len(running) >= width or (name is None and running):
        pid, status = os.wait()
        if status:
            failed.append(running.pop(pid))
        else:
            running.pop(pid)
    if name is None:
        continue
    pid = os.fork()
    if pid == 0:  # a child that has imported nothing of the package: this module first
        try:
            importlib.import_module(name)
        except BaseException as exc:
            print(f"{name}: {type(exc).__name__}: {exc}", flush=True)
            os._exit(1)
        os._exit(0)
    running[pid] = name
sys.exit(1 if failed else 0)
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_every_module_imports_first_on_its_own():
    # Lazy package names change which module loads first; two modules that import each other
    # (the scenario and effects schemas) must still load whichever is asked for first.
    names = sorted(
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for pkg in ("plants", "controllers", "study", "reports")
        for p in (ROOT / pkg).rglob("*.py")
        if p.name != "__main__.py"
    )
    out = subprocess.run(
        [sys.executable, "-c", _IMPORT_ALONE, *names],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
