"""The report of a results folder: a typeset ``report.pdf`` (Typst), its web view ``index.md``,
the figures (SVG) and tables (Markdown, CSV, LaTeX). The only module of :mod:`reports` that
touches disk; every file it writes is written atomically (a temporary file in the same folder,
then :func:`os.replace`), so an interrupted report leaves the previous one whole.

Input (as the study runner writes it)::

    RESULTS/config.resolved.yaml   the study (its claims, cases, controllers)
    RESULTS/manifest.json          (optional) run statuses, timing, versions, git commit
    RESULTS/summary.csv            one row per run: id, label, rig, status, swept keys, metrics
    RESULTS/runs/<id>.npz          one Record per run

Output, under ``RESULTS/report/``::

    report.pdf, report.typ         the document and its Typst source
    index.md                       the same content as a web page
    contents.json                  sections, figures and tables in order, with their numbers
    figure_cache.json              what each figure was drawn from (reports.figcache): a
                                   report made again draws only the figures that changed
    figures/<name>.svg             each figure (vector; what report.pdf embeds)
    figures/<name>.png, .pdf       with ``formats=``: each figure also as PNG (200 dpi) / PDF
    tables/<name>.md, .csv, .tex   each table (LaTeX with booktabs)
    anim_<panel>.gif               with ``gif=True``: one small animation per panel

The document: title, date, commit; the verdict of the study's claims (:mod:`reports.claims`);
the setup (cases, controllers); the results at a glance (the main metric's heat map over a
two-key sweep.grid, :mod:`reports.grid`; per panel every controller's max |e| and return time
against the reference controller; each sweep against the reference; the headroom map when the
study sweeps the box alone); paper-style figures (per panel the reference and
up to :data:`MAX_LABELS` - 1 others over time, and their cable tensions); beside the paper's
printed numbers; an appendix with the per-run figures, the result tables and the resolved config.

Panels are (rig, case, grid point): a ``sweep.grid`` over a key every controller takes (e.g.
``limits.box.upper``) makes one panel per value. Up to :data:`MAX_PANELS` are drawn; a grid with
more gets the points :func:`panel_picks` picks (the lowest, highest and median main metric, the
centre, the corners; each caption names its rule), else the first ones. In each panel the
first run (in summary order) of each controller label speaks for it; a controller's own sweep
(``LABEL:key``) is drawn against the reference in the sweep figures.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: the report only ever writes files

from study.core.bands import BAND, BAND_ANGLE  # noqa: E402
from study.core.record import Record, RecordError  # noqa: E402
from study.core.resultsio import (  # noqa: E402
    ResultsError,
    check_target,
    read_manifest,
    read_resolved_config,
    refuse_symlinks,
)

from . import claims as C  # noqa: E402
from . import tables as T  # noqa: E402, F401  (re-exported)
from .answer import _best_words, answer_sentences, case_answers, case_facts  # noqa: E402
from .answerfig import answer_payload  # noqa: E402
from .appendix import panel_results_table  # noqa: E402, F401
from .document import atomic_write, compile_pdf  # noqa: E402
from .draw import _draw, _draw_all, figure_of  # noqa: E402, F401  (re-exported)
from .errors import ReportError  # noqa: E402
from .factors import figure_rows  # noqa: E402
from .figcache import CACHE_FILE  # noqa: E402
from .jobs import (  # noqa: E402, F401
    COMPARE_LABELS,
    MAX_PANELS,
    FigJob,
    _lab,
    _rid,
    _slug,
    metric_label,
    without_unkept,  # noqa: E402
)
from .outputs import write_outputs  # noqa: E402
from .pages import _Context, _document  # noqa: E402
from .panels import (  # noqa: E402, F401  (re-exported: the tests read them here)
    _all_panels,
    _glance_columns,
    _has_angles,
    _load,
    _panel_key,
    _panel_records,
    _panels,
    _picks_note,
    figure_names,
    label_groups,
    panel_params,
    panel_picks,
    sweep_axes,
)
from .plan import _plan  # noqa: E402
from .setup import case_table, controller_table, verdict_table  # noqa: E402, F401
from .studyfacts import limit_kinds  # noqa: E402
from .style import Palette  # noqa: E402
from .summary import summarise  # noqa: E402
from .sweepjobs import _grid_jobs, _heatmap_caption, _robustness_jobs  # noqa: E402, F401
from .tables import Table, classify_columns, paper_table, read_summary, results_tables  # noqa: E402
from .webview import _index  # noqa: E402

__all__ = [
    "make_report",
    "ReportError",
    "MAX_PANELS",
    "DEFAULT_FORMATS",
    "FORMATS",
    "figure_formats",
    "label_groups",
    "sweep_axes",
]

#: Frames of each animation (``gif=True``): a few seconds of encoding per panel.
GIF_FRAMES = 40
#: The figure files a report writes by default (``make_report(formats=...)``): SVG only, which
#: keeps the section4b report within its 10 s on 2 cores; PNG and PDF on request.
DEFAULT_FORMATS = ("svg",)
#: Figure formats ``make_report`` can write.
FORMATS = ("svg", "png", "pdf")


def figure_formats(formats: Sequence[str] | str) -> tuple[str, ...]:
    """The figure formats to write, from a sequence or a comma-separated string: known ones
    only (:data:`FORMATS`), SVG first and always (the document embeds it), no repeats.

    Raises
    ------
    ReportError
        Naming an unknown format and the known ones.
    """
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    items = [str(f).strip().lower().lstrip(".") for f in items if str(f).strip()]
    bad = [f for f in items if f not in FORMATS]
    if bad:
        raise ReportError(
            f"formats: unknown figure format {bad[0]!r}; expected some of {', '.join(FORMATS)}"
        )
    return tuple(dict.fromkeys(["svg", *items]))


def _read_optional(reader, path: Path) -> dict:
    """A results-folder file the report can do without (``config.resolved.yaml``,
    ``manifest.json``), read by ``reader`` from :mod:`study.core.resultsio`: ``{}`` when it is
    missing; a file that is there but unusable (edited by hand, cut short, binary) is one
    :class:`ReportError` line naming it, never a silent empty mapping."""
    if not path.exists():
        return {}
    try:
        return reader(path)
    except ResultsError as exc:
        raise ReportError(str(exc)) from None


# ---------------------------------------------------------------------------- the report


def _summary_rows(results_dir: Path) -> list[dict]:
    summary = results_dir / "summary.csv"
    if not summary.is_file():
        if (results_dir / "journal.jsonl").is_file():  # a runner stopped before it wrote one
            raise ReportError(
                f"{summary}: no summary.csv yet: the sweep was stopped before it wrote one "
                "(its finished runs are in journal.jsonl); run the same `cdr-study run` again "
                "to finish it and write the summary"
            )
        raise ReportError(f"{summary}: no summary.csv (is {results_dir} a results folder?)")
    rows = read_summary(summary)
    if not rows:
        raise ReportError(f"{summary}: no runs")
    return rows


def _sayer(progress: bool | None):
    """A function printing one progress line to stderr (default: when it is a terminal)."""
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        return lambda msg: print(f"report: {msg}", file=sys.stderr, flush=True)
    return lambda msg: None


def _report_folder(results_dir: Path) -> Path:
    out = results_dir / "report"
    try:  # a link inside the results folder (report/, a figure...): before anything is written
        refuse_symlinks(results_dir)
    except ResultsError as exc:
        raise ReportError(str(exc)) from None
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    return out


def _read_claims(config: dict, rows, manifest: dict, results_dir: Path) -> tuple:
    """The study's claims, parsed and evaluated on the rows: (parsed, evaluated)."""
    try:
        parsed = C.parse_claims(config.get("claims"), str(results_dir / "config.resolved.yaml"))
        return parsed, C.evaluate_claims(parsed, rows, C.merged_runs(manifest))
    except ValueError as exc:  # a ConfigError: it names the file and the key
        raise ReportError(str(exc)) from None


def _figure_jobs(results_dir, config, drawn, roles, panels, palette, claims, cols, picks):
    """Every figure of the report, numbered in order (page 1's first); and the grid's jobs,
    the cases' plain words and page 1's answer. ``cols``: (band, band angle, error column,
    return-time column)."""
    band, band_angle, err_col, settle_col = cols
    jobs_list = _plan(
        results_dir, drawn, roles, panels, palette, band, err_col, settle_col, claims,
        band_angle, picks=picks, limits=limit_kinds(config),
    )  # fmt: skip
    facts = case_facts(config)
    answer = answer_sentences(
        claims, facts, [k for k in ("box", "torque") if k in limit_kinds(config)]
    )
    grid_jobs = _grid_jobs(config, drawn, roles, err_col, results_dir)
    jobs_list = (
        _board_jobs(config, drawn)
        + _answer_jobs(claims, facts)
        + _robustness_jobs(config, drawn, panels, results_dir, claims)
        + grid_jobs
        + jobs_list
    )
    jobs_list, unkept = without_unkept(jobs_list, config)
    _page_one_figure(jobs_list)
    for k, j in enumerate(jobs_list, 1):
        j.number = k
    return jobs_list, grid_jobs, facts, answer, unkept


def _panel_notes(left_out, picks, all_panels, panels, roles, err_col, grid: bool) -> tuple:
    """What the report says of the panels not drawn: (notes, the glance figures' note)."""
    if left_out and picks:
        return [], _picks_note(all_panels, panels, roles, err_col, grid)
    if not left_out:
        return [], ""
    # Panel keys can carry whole references (JSON): name a few, shortened, not all.
    shown = [k if len(k) <= 40 else k[:37] + "..." for k in left_out[:6]]
    more = f" and {len(left_out) - len(shown)} more" if len(left_out) > len(shown) else ""
    note = (
        f"{len(left_out)} panel(s) not drawn (over {MAX_PANELS}): "
        + ", ".join(shown)
        + more
        + " (the results tables in the appendix have every run)."
    )
    return [note], ""


def _summary_sentences(results_dir: Path, rows, band: float, band_angle: float) -> list[str]:
    by_rig = {r.get("rig"): r for r in reversed(rows)}  # one record per rig says if it has angles
    angles = any(_has_angles([results_dir / "runs" / f"{_rid(r)}.npz"]) for r in by_rig.values())
    return summarise(rows, band, band_angle if angles else None)


def _compose(results_dir: Path, rows, out: Path, jobs, say, formats) -> tuple:
    """Plan and draw the figures, write the tables; returns the document's context, the
    panels and the figures that could not be drawn ((number, why) pairs)."""
    config = _read_optional(read_resolved_config, results_dir / "config.resolved.yaml")
    manifest = _read_optional(read_manifest, results_dir / "manifest.json")
    name = str(config.get("name") or manifest.get("study") or results_dir.name)
    band = float((config.get("metrics") or {}).get("band", BAND))
    band_angle = float((config.get("metrics") or {}).get("band_angle", BAND_ANGLE))
    roles = classify_columns(rows)
    roles["panel_params"] = panel_params(rows, roles)
    parsed, claims = _read_claims(config, rows, manifest, results_dir)
    err_col, settle_col = _glance_columns(rows, claims)
    # The tuning factor's detuned runs are in the factor table and the tables, in no per-case
    # figure (reports/factors.py, figure_rows); every other run is drawn as before.
    drawn = figure_rows(config, rows, parsed)
    palette = Palette(figure_names(drawn, roles))  # every figure (and report) agrees
    all_panels = _all_panels(drawn, roles)
    picks = panel_picks(all_panels, roles, err_col)
    panels, left_out = _panels(drawn, roles, err_col, picks)
    cols = (band, band_angle, err_col, settle_col)
    jobs_list, grid_jobs, facts, answer, unkept = _figure_jobs(
        results_dir, config, drawn, roles, panels, palette, claims, cols, picks
    )
    say(f"{len(rows)} runs, {len(panels)} panel(s), {len(jobs_list)} figures")
    failed = _draw_all(jobs_list, out / "figures", palette.colors(), jobs, say, formats)
    tables = _write_tables(out, rows, roles)
    notes = _left_out_records(results_dir, rows) + ([unkept] if unkept else [])
    notes += [f"Figure {n} could not be drawn: {why}" for n, why in failed]
    more, glance_note = _panel_notes(
        left_out, picks, all_panels, panels, roles, err_col, bool(grid_jobs)
    )
    sentences = _summary_sentences(results_dir, rows, band, band_angle)
    ctx = _Context(
        name, config, manifest, rows, roles, claims, jobs_list, tables, notes + more, sentences,
        band, err_col, settle_col, {n for n, _ in failed}, formats, glance_note, answer, facts,
    )  # fmt: skip
    return ctx, panels, failed


def _typeset(ctx, out: Path, results_dir: Path, panels, failed, gif: bool, say) -> Path:
    """Compile the PDF and write the contents, the web view and the list of outputs."""
    doc, contents = _document(ctx)
    say("typesetting")
    try:
        pdf_path = compile_pdf(doc.source(), out, out / "report.pdf")
    except RuntimeError as exc:
        raise ReportError(str(exc)) from None
    gifs = _gifs(out, panels, _load(results_dir, panels)[0]) if gif else []
    # a figure that could not be drawn is a fault of the report: listed, and the command says so
    by_number = {j.number: j for j in ctx.figs}
    contents += [
        {"kind": "failed figure", "name": by_number[n].name, "why": why} for n, why in failed
    ]
    atomic_write(out / "contents.json", json.dumps(contents, indent=1) + "\n")
    atomic_write(out / "index.md", _index(ctx, gifs))
    write_outputs(out, _written(ctx, gifs, pdf_path))
    return pdf_path


def make_report(
    results_dir: Path | str,
    *,
    gif: bool = False,
    jobs: int | None = None,
    progress: bool | None = None,
    formats: Sequence[str] | str = DEFAULT_FORMATS,
) -> Path:
    """Write the report of a results folder; see the module docstring for what is written.

    Parameters
    ----------
    results_dir : path
        A study's results folder (holds ``summary.csv`` and ``runs/``).
    gif : bool
        Also write one small animation per panel (a few seconds each).
    jobs : int, optional
        Worker processes drawing the figures (default: up to 2, the CPUs there are).
    progress : bool, optional
        Print progress to stderr (default: when stderr is a terminal).
    formats : sequence of {"svg", "png", "pdf"} or str
        The files written per figure (a comma-separated string is accepted, as
        ``--formats svg,png,pdf`` gives it). SVG is always written: the document embeds it.
        Default :data:`DEFAULT_FORMATS`; each extra format costs about as much time again as
        the SVG (~0.3 s per figure; docs/study.md has the measured report times).

    Returns
    -------
    Path
        ``results_dir/report/report.pdf``.

    Raises
    ------
    ReportError
        When ``summary.csv`` is missing or empty, a format is unknown, or the document does
        not compile.
    """
    t0 = time.perf_counter()
    formats = figure_formats(formats)
    results_dir = Path(results_dir)
    rows = _summary_rows(results_dir)
    say = _sayer(progress)
    out = _report_folder(results_dir)
    ctx, panels, failed = _compose(results_dir, rows, out, jobs, say, formats)
    pdf_path = _typeset(ctx, out, results_dir, panels, failed, gif, say)
    say(f"made in {time.perf_counter() - t0:.1f} s")  # the caller prints the path
    return pdf_path


# ---------------------------------------------------------------------------- what to draw
def _headroom_varies(points) -> bool:
    """Some rig, hold and limit kind is compared at two headrooms or more."""
    heads: dict[tuple, set] = {}
    for p in points:
        if math.isfinite(p["headroom"]):
            heads.setdefault((p["kind"], p["rig"], p["hold"]), set()).add(round(p["headroom"], 9))
    return any(len(h) > 1 for h in heads.values())


def _board_jobs(config, rows) -> list[FigJob]:
    """Page 1's figure of a study with a ``leaderboard:`` (:mod:`reports.boardfig`): the rank
    of every controller in every case on its first metric."""
    spec = config.get("leaderboard")
    if not spec:
        return []
    from .boardfig import rank_map_payload
    from .labels import metric_label as words_of
    from .leaderboard import leaderboard

    metric = spec["metrics"][0]
    board = leaderboard(rows, metric, spec.get("cases") or ())
    if not board.ranks:
        return []
    words = words_of(metric, unit="")
    caption = (
        f"Rank of each controller in each case on {words} (1 the best; within the margin of "
        "practical equivalence a rank is shared; a run that stopped ranks last; white: the "
        "controller does not run in that case). Rows by median rank."
    )
    return [FigJob("leaderboard", caption, "answer", "leaderboard", rank_map_payload(board, words))]


def _answer_jobs(claims, facts) -> list[FigJob]:
    """Page 1's figure (:mod:`reports.answerfig`), when a comparison claim compares the
    subject with others: the subject minus the best other per case, against the headroom where
    some rig, hold and limit kind has two headrooms or more, else per case."""
    answers = case_answers(claims)
    payload = answer_payload(answers, facts)
    if not payload["points"]:
        return []
    subj = payload["subject"]
    best = "the best MPC" if _best_words(claims) == "best MPC" else "the best other controller"
    if not _headroom_varies([p for p in payload["points"] if p["kind"]]):
        # the cases share their headroom (a robustness study: effects, not limits, vary)
        return [
            FigJob(
                "answer",
                f"{subj} minus {best} of each case (the one with the best value there), on "
                f"each claim's metric, per case. Left of zero {subj} is better. Hollow: a tie, "
                "inside the claim's margin (grey bar); a triangle on the edge: a failed run "
                "or one never back within the band (named). Colour and marker: rig.",
                "answer",
                "answer",
                {**payload, "axis": "case"},
            )
        ]
    payload = {**payload, "points": [p for p in payload["points"] if p["kind"]]}
    kinds = [
        k for k in ("box", "torque", "tension") if any(p["kind"] == k for p in payload["points"])
    ]
    return [
        FigJob(
            "answer",
            f"{subj} minus {best} of each case (the one with the best value "
            "there), on each claim's metric, against the headroom above the weight ("
            + "; ".join(
                {
                    "box": "box: the box's upper bound minus m g",
                    "torque": "motor torque: the vertical force the caps allow at the target, "
                    "minus m g",
                    "tension": "tension caps: the vertical force they allow at the target, "
                    "minus m g",
                }[k]
                for k in kinds
            )
            + "). Below zero "
            f"{subj} is better. Hollow: a tie, inside the claim's margin (grey bar). "
            "Colour and marker: rig; line: hold.",
            "answer",
            "answer",
            {**payload, "axis": "headroom"},
        )
    ]


def _page_one_figure(jobs: list[FigJob]) -> None:
    """Page 1 holds a figure: where there is no answer figure (no comparison claim), the
    first at-a-glance figure moves there."""
    if any(j.section == "answer" for j in jobs):
        return
    first = next((j for j in jobs if j.section == "glance"), None)
    if first is not None:
        first.section = "answer"


# ---------------------------------------------------------------------------- drawing


# ---------------------------------------------------------------------------- tables
def _write_tables(out: Path, rows, roles) -> list[tuple[str, Table]]:
    untimed = _untimed_runs(out.parent, rows, roles)
    tables = results_tables(rows, untimed) + [paper_table(rows)]
    slugs = ["tracking", "effort"][: len(tables) - 1] + ["paper"]
    if len(tables) - 1 > 2:
        slugs = [_slug(t.title) for t in tables[:-1]] + ["paper"]
    pairs = list(zip(slugs, tables, strict=True))
    for slug, tab in pairs:
        atomic_write(out / "tables" / f"{slug}.md", tab.to_markdown())
        atomic_write(out / "tables" / f"{slug}.csv", tab.to_csv())
        atomic_write(out / "tables" / f"{slug}.tex", tab.to_latex(f"tab:{slug}"))
    return pairs


def _left_out_records(results_dir: Path, rows) -> list[str]:
    """A note (and a ``warning:`` line on stderr) for each record of a run of the summary that
    is not drawn because it is no run of this folder (another run's or another study's:
    :func:`study.core.record.foreign`) or declares more than its file holds; the figures that
    need it say they could not be drawn. A run without a record (it failed) is no news."""
    notes = []
    for r in rows:
        rid = _rid(r)
        path = results_dir / "runs" / f"{rid}.npz"
        if not rid or not path.is_file():
            continue
        try:
            Record.read_meta(path, checked=True)
        except RecordError as exc:
            why = str(exc).removeprefix(f"{path}: ")
            print(f"warning: {path}: {why}; the figures that need it are left out", file=sys.stderr)
            notes.append(f"The record of run {rid} is not drawn: {why}.")
    return notes


def _untimed_runs(results_dir: Path, rows, roles) -> set[str]:
    """Ids of the runs whose steps were not timed one by one (the compiled law), as their
    records say (:func:`reports.figures.timed_per_step`). Such a run gives every step the same
    share of the kernel's wall time, so only runs whose median step equals their p95 can be
    one: just their records are opened. A record that cannot be read is left to the figures
    (which name it)."""
    from . import figures as F

    if roles["id"] is None:
        return set()
    out = set()
    for r in rows:
        med, p95 = C._num(r.get("solve_median")), C._num(r.get("solve_p95"))
        if med is None or p95 is None or med != p95:
            continue
        rid = str(r.get(roles["id"]))
        try:
            rec = Record.load(results_dir / "runs" / f"{rid}.npz", checked=True)
        except (OSError, ValueError):
            continue
        if F.timed_per_step(rec) is False:
            out.add(rid)
    return out


#: Controllers outside a sweep drawn as horizontal reference lines in its plot, at most.


def _gifs(out: Path, panels, records) -> list[Path]:
    from matplotlib.animation import PillowWriter

    from . import figures as F

    paths = []
    for pname, labels in panels.items():
        recs = _panel_records(labels, records)
        if not recs:
            continue
        rec = next(iter(recs.values()))
        anim = F.animate_run(rec, frames=GIF_FRAMES)
        path = out / f"anim_{_slug(pname)}.gif"
        tmp = path.with_name(f".{path.name}.tmp.gif")  # atomic: a temp file, then replace
        check_target(path), check_target(tmp)  # never through a link
        anim.save(tmp, writer=PillowWriter(fps=12), dpi=100)
        os.replace(tmp, path)
        paths.append(path)
    return paths


def _written(ctx, gifs, pdf_path: Path) -> list[Path]:
    """Every file this report wrote: the figures drawn (each format), the tables, the
    animations, the PDF and its source, the web view."""
    out = pdf_path.parent
    figs = [
        out / "figures" / f"{j.name}.{fmt}"
        for j in ctx.figs
        if j.number not in ctx.failed
        for fmt in ("svg", *ctx.formats)
    ]
    tabs = [out / "tables" / f"{s}.{ext}" for s, _ in ctx.tables for ext in ("md", "csv", "tex")]
    own = [pdf_path, pdf_path.with_suffix(".typ"), out / "index.md", out / "contents.json"]
    own.append(out / CACHE_FILE)  # the figure cache's index (reports.figcache)
    return [*own, *figs, *tabs, *gifs]


# ---------------------------------------------------------------------------- the document
