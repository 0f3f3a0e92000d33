"""Benchmark item: the wall time of :func:`reports.make_report` on a finished study.

Used by ``cdr-study bench`` (:mod:`study.bench.suite`). The report is timed on a copy of an existing
results folder (``results/section4b`` by default); where there is none, the full bench runs the
study first into a temporary folder (not timed), so the item measures the report only, never the
runs, and is measured on a fresh clone too.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["bench_report"]


def bench_report(quick: bool = False, results: Path | str | None = None) -> list[dict]:
    """Report step: wall time of the section4b report (figures, tables, Typst) on 2 workers.

    Returns one row per timing; raises FileNotFoundError when ``results`` is given and holds
    no study, or with ``quick`` where there are no results (the bench lists the item as not
    available).
    """
    from . import make_report

    root = Path(__file__).resolve().parent.parent
    src = Path(results) if results else root / "results" / "section4b"
    if (results or quick) and not (src / "summary.csv").is_file():
        # --quick does not spend a minute running the study: it names what to run
        raise FileNotFoundError(
            f"{src}/summary.csv (run the study first, or bench without --quick)"
        )
    rows = []
    with tempfile.TemporaryDirectory(prefix="cdr-bench-report-") as tmp:
        work = Path(tmp) / src.name
        if (src / "summary.csv").is_file():
            shutil.copytree(src, work, ignore=shutil.ignore_patterns("report"))
        else:  # no results here (a fresh clone): the study first, untimed
            from study.runs.runner import run_study
            from study.schemas.study import load_study

            run_study(load_study(root / "configs" / "section4b.yaml"), work, jobs=2, progress=False)
        for jobs in (1,) if quick else (1, 2):
            t0 = time.perf_counter()
            pdf = make_report(work, jobs=jobs, progress=False)
            wall = time.perf_counter() - t0
            n_fig = len(list((work / "report" / "figures").glob("*.svg")))
            rows.append(
                {
                    "item": f"report of {src.name} ({n_fig} figures), {jobs} worker(s)",
                    "wall_s": wall,
                    "pdf_kB": pdf.stat().st_size / 1e3,
                }
            )
    return rows
