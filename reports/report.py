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
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

from .errors import ReportError  # noqa: F401  (re-exported)

matplotlib.use("Agg")  # no display: the report only ever writes files

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from study.core.bands import BAND, BAND_ANGLE, band_words, rotational  # noqa: E402
from study.core.record import Record, RecordError  # noqa: E402
from study.core.resultsio import ResultsError, read_manifest, read_resolved_config  # noqa: E402

from . import claims as C  # noqa: E402
from .applies import applies_to, cell_text  # noqa: E402
from .document import Document, atomic_write, compile_pdf  # noqa: E402
from .outputs import write_outputs  # noqa: E402
from .studyfacts import (  # noqa: E402
    LIMIT_KINDS,
    binding_words,
    case_scenarios,
    is_paper_study,
    limit_kinds,
)
from .style import Palette  # noqa: E402
from .summary import summarise  # noqa: E402
from .tables import Table, classify_columns, paper_table, read_summary, results_tables  # noqa: E402
from .tableshape import check_rows  # noqa: E402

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

#: Panels (rig x case x grid point) drawn at most; the rest are listed as left out.
MAX_PANELS = 8
#: Panels per rig and case at least, for the grid points shown to be picked by a rule
#: (:func:`panel_picks`: the lowest, the highest, the centre ...); with less room, the first.
MIN_PICKS = 3
#: Controllers per comparison figure at most (the reference and the next ones).
MAX_LABELS = 6
#: Controllers per paper-style comparison figure (the reference and the first three compared).
COMPARE_LABELS = 4
#: Controllers per tension figure (the reference and the next two: the paper's Figs. 14-15).
TENSION_LABELS = 3
#: Frames of each animation (``gif=True``): a few seconds of encoding per panel.
GIF_FRAMES = 40
#: Figures drawn on a worker pool when there are at least this many (and jobs > 1).
POOL_MIN = 6
#: The figure files a report writes by default (``make_report(formats=...)``): SVG only, which
#: keeps the section4b report within its 10 s on 2 cores; PNG and PDF on request.
DEFAULT_FORMATS = ("svg",)
#: Figure formats ``make_report`` can write.
FORMATS = ("svg", "png", "pdf")
#: Resolution of the PNG figures (dots per inch): 700 px across an IEEE column.
PNG_DPI = 200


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


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")[:40] or "x"


def panel_params(rows: Sequence[Mapping], roles) -> list[str]:
    """Swept columns that every controller takes (no ``LABEL:`` prefix) and the case does not
    fix: a ``sweep.grid`` over such a key gives each value a panel of its own."""
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    out = []
    for p in roles["params"]:
        if p.lower() in ("case", "seed") or ":" in p:
            continue
        if case_k and C._lockstep(rows, case_k, p):  # set by the case: not a grid of its own
            continue
        out.append(p)
    return out


def _panel_key(r: Mapping, roles) -> str:
    rig_k = roles["rig"]
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    rig = str(r.get(rig_k) or "rig") if rig_k else "rig"
    case = str(r.get(case_k) or "") if case_k else ""
    key = f"{rig}/{case}" if case else rig  # "/": _title tells the rig from the case
    for p in roles.get("panel_params", ()):
        key += f" {p.rsplit('.', 1)[-1]}={C.fmt_value(r.get(p))}"
    return key


def _all_panels(rows, roles) -> dict[str, dict[str, Mapping]]:
    """``{panel name: {label: row}}``: per (rig, case, grid point), the first row of each
    label, every panel."""
    lab_k = roles["label"]
    panels: dict[str, dict[str, Mapping]] = {}
    for r in rows:
        labels = panels.setdefault(_panel_key(r, roles), {})
        labels.setdefault(str(r.get(lab_k) or "run") if lab_k else "run", r)
    return panels


def _panels(
    rows, roles, metric: str | None = None, picks: dict[str, list[str]] | None = None
) -> tuple[dict[str, dict[str, Mapping]], list[str]]:
    """The panels drawn (at most :data:`MAX_PANELS`) and the names of those left out: the
    ones :func:`panel_picks` picked (``picks``, or computed from ``metric``) where the panels
    are grid points, else the first ones."""
    panels = _all_panels(rows, roles)
    names = list(panels)
    if picks is None:
        picks = panel_picks(panels, roles, metric)
    if picks:
        return {k: panels[k] for k in names if k in picks}, [k for k in names if k not in picks]
    return {k: panels[k] for k in names[:MAX_PANELS]}, names[MAX_PANELS:]


def _budgets(sizes: Sequence[int], total: int) -> list[int]:
    """``total`` panels shared among groups of ``sizes`` points: evenly, a group's unused
    share passed on to the others in order."""
    out = [0] * len(sizes)
    left = total
    while left > 0 and any(o < s for o, s in zip(out, sizes, strict=True)):
        needy = [i for i, (o, s) in enumerate(zip(out, sizes, strict=True)) if o < s]
        share = max(1, left // len(needy))
        for i in needy:
            give = min(share, sizes[i] - out[i], left)
            out[i] += give
            left -= give
            if left == 0:
                break
    return out


def panel_picks(panels, roles, metric: str | None) -> dict[str, list[str]]:
    """When the panels are the points of a sweep.grid and more than :data:`MAX_PANELS`: the
    ones to draw, each with the rules that picked it (:func:`reports.grid.pick_points`; per
    rig and case, the panels shared among them), ``{panel name: reasons}``; ``{}`` when every
    panel is drawn, the panels are not grid points, or a rig and case would get fewer than
    :data:`MIN_PICKS` of its points (many cases: then the first panels are drawn).

    The values ranked are the main metric (``metric``) of each point's reference controller
    (the run its figures draw), of finished runs only.
    """
    from . import grid as G

    params = roles.get("panel_params") or []
    if len(panels) <= MAX_PANELS or not params:
        return {}
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    groups: dict[tuple, list[str]] = {}
    for pname, labels in panels.items():
        r0 = next(iter(labels.values()))
        rig = r0.get(roles["rig"]) if roles["rig"] else None
        groups.setdefault((repr(rig), repr(r0.get(case_k)) if case_k else ""), []).append(pname)
    if len(groups) >= MAX_PANELS:
        return {}
    sizes = [len(g) for g in groups.values()]
    budgets = _budgets(sizes, MAX_PANELS)
    if any(b < min(s, MIN_PICKS) for b, s in zip(budgets, sizes, strict=True)):
        return {}  # too little room per case to show a range: the first panels, as listed
    st_k = roles["status"]
    words = metric_label(metric)[0].split(" (")[0] if metric else ""
    picks: dict[str, list[str]] = {}
    for names, budget in zip(groups.values(), budgets, strict=True):
        firsts = [next(iter(panels[n].values())) for n in names]
        moving = [p for p in params if len({repr(r.get(p)) for r in firsts}) > 1]
        axes = [G.grid_axis(firsts, p)["cells"] for p in moving]
        coords = [tuple(ax.index(repr(r.get(p))) for ax, p in zip(axes, moving, strict=True))
                  for r in firsts]  # fmt: skip
        ref = _reference_label(panels[names[0]])
        values = []
        for n in names:
            row = panels[n].get(ref)
            ok = row is not None and (not st_k or str(row.get(st_k) or "ok") == "ok")
            values.append(_f(row.get(metric)) if ok and metric else math.nan)
        for k, reasons in G.pick_points(
            coords, values, [len(a) for a in axes], budget, f"{words} of {ref}"
        ):
            picks[names[k]] = reasons
    return picks


def label_groups(labels: list[str], size: int = MAX_LABELS, first: str | None = None) -> list:
    """Split a panel's labels into groups of at most ``size`` for the comparison figures.

    Every group starts with the reference label (``first``, default the first label), so each
    figure shows the others against it; the other labels are spread evenly, in order, and each
    appears in exactly one group.

    Returns
    -------
    list of list of str
    """
    if len(labels) <= size:
        return [list(labels)]
    ref = first if first in labels else labels[0]
    rest = [lab for lab in labels if lab != ref]
    n = math.ceil(len(rest) / (size - 1))
    k = math.ceil(len(rest) / n)
    return [[ref, *rest[i : i + k]] for i in range(0, len(rest), k)]


def _reference_label(labels: Mapping[str, Mapping]) -> str:
    # The envelope controller is the one the study compares against; else the first label.
    for lab, row in labels.items():
        if str(row.get("controller") or row.get("controller_name") or "").lower() == "envelope":
            return lab
    for lab in labels:
        if lab.lower().startswith("env"):
            return lab
    return next(iter(labels))


def _load(results_dir: Path, panels) -> tuple[dict[str, Record], list[tuple[str, str]]]:
    records, missing = {}, []
    for labels in panels.values():
        for row in labels.values():
            rid = str(row.get("id") or row.get("run_id") or "")
            if not rid or rid in records:
                continue
            path = results_dir / "runs" / f"{rid}.npz"
            try:
                rec = Record.load(path)
            except (OSError, ValueError, KeyError) as exc:
                missing.append((rid, f"{type(exc).__name__}: {exc}"))
                continue
            if rec.t.size == 0:
                missing.append((rid, "empty record"))
                continue
            records[rid] = rec
    return records, missing


def _panel_records(labels: Mapping[str, Mapping], records) -> dict[str, Record]:
    out = {}
    for label, row in labels.items():
        rec = records.get(str(row.get("id") or row.get("run_id") or ""))
        if rec is not None:
            out[label] = rec
    return out


# ---------------------------------------------------------------------------- the report
@dataclass
class FigJob:
    """One figure to draw: ``kind`` names a drawing function of :func:`_draw`; ``payload``
    is plain data (labels, record paths, summary rows), so a job can go to a worker process."""

    name: str
    caption: str
    section: str  # "glance", "paper", "appendix"
    kind: str
    payload: dict = field(default_factory=dict)
    number: int = 0
    width: float = 0.0  # in, once drawn
    #: Sentences the document prints before the figure (what it shows, with numbers).
    lead: list[str] = field(default_factory=list)
    #: What the figure shows, for the sentence that introduces ``lead``.
    lead_what: str = ""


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
    summary = results_dir / "summary.csv"
    if not summary.is_file():
        raise ReportError(f"{summary}: no summary.csv (is {results_dir} a results folder?)")
    rows = read_summary(summary)
    if not rows:
        raise ReportError(f"{summary}: no runs")
    if progress is None:
        progress = sys.stderr.isatty()
    say = (
        (lambda msg: print(f"report: {msg}", file=sys.stderr, flush=True))
        if progress
        else (lambda msg: None)
    )
    out = results_dir / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    config = _read_optional(read_resolved_config, results_dir / "config.resolved.yaml")
    manifest = _read_optional(read_manifest, results_dir / "manifest.json")
    name = str(config.get("name") or manifest.get("study") or results_dir.name)
    band = float((config.get("metrics") or {}).get("band", BAND))
    band_angle = float((config.get("metrics") or {}).get("band_angle", BAND_ANGLE))

    roles = classify_columns(rows)
    roles["panel_params"] = panel_params(rows, roles)
    palette = Palette(_lab(r, roles) for r in rows)  # every figure (and report) agrees
    try:
        parsed = C.parse_claims(config.get("claims"), str(results_dir / "config.resolved.yaml"))
        claims = C.evaluate_claims(parsed, rows, C.merged_runs(manifest))
    except ValueError as exc:  # a ConfigError: it names the file and the key
        raise ReportError(str(exc)) from None
    err_col, settle_col = _glance_columns(rows, claims)
    all_panels = _all_panels(rows, roles)
    picks = panel_picks(all_panels, roles, err_col)
    panels, left_out = _panels(rows, roles, err_col, picks)
    jobs_list = _plan(
        results_dir,
        rows,
        roles,
        panels,
        palette,
        band,
        err_col,
        settle_col,
        claims,
        band_angle,
        picks=picks,
        limits=limit_kinds(config),
    )
    grid_jobs = _grid_jobs(config, rows, roles, err_col, results_dir)
    jobs_list = _robustness_jobs(config, rows, panels, results_dir) + grid_jobs + jobs_list
    for k, j in enumerate(jobs_list, 1):
        j.number = k
    say(f"{len(rows)} runs, {len(panels)} panel(s), {len(jobs_list)} figures")
    failed = _draw_all(jobs_list, out / "figures", palette.colors(), jobs, say, formats)

    tables = _write_tables(out, rows, roles)
    notes = [f"Figure {n} could not be drawn: {why}" for n, why in failed]
    glance_note = ""
    if left_out and picks:
        glance_note = _picks_note(all_panels, panels, roles, err_col, bool(grid_jobs))
    elif left_out:
        # Panel keys can carry whole references (JSON): name a few, shortened, not all.
        shown = [k if len(k) <= 40 else k[:37] + "..." for k in left_out[:6]]
        more = f" and {len(left_out) - len(shown)} more" if len(left_out) > len(shown) else ""
        notes.append(
            f"{len(left_out)} panel(s) not drawn (over {MAX_PANELS}): "
            + ", ".join(shown)
            + more
            + " (the results tables in the appendix have every run)."
        )
    by_rig = {r.get("rig"): r for r in reversed(rows)}  # one record per rig says if it has angles
    angles = any(_has_angles([results_dir / "runs" / f"{_rid(r)}.npz"]) for r in by_rig.values())
    sentences = summarise(rows, band, band_angle if angles else None)
    ctx = _Context(
        name,
        config,
        manifest,
        rows,
        roles,
        claims,
        jobs_list,
        tables,
        notes,
        sentences,
        band,
        err_col,
        settle_col,
        {n for n, _ in failed},
        formats,
        glance_note,
    )
    doc, contents = _document(ctx)
    say("typesetting")
    try:
        pdf_path = compile_pdf(doc.source(), out, out / "report.pdf")
    except RuntimeError as exc:
        raise ReportError(str(exc)) from None
    gifs = _gifs(out, panels, _load(results_dir, panels)[0]) if gif else []
    atomic_write(out / "contents.json", json.dumps(contents, indent=1) + "\n")
    atomic_write(out / "index.md", _index(ctx, gifs))
    write_outputs(out, _written(ctx, gifs, pdf_path))
    say(f"made in {time.perf_counter() - t0:.1f} s")  # the caller prints the path
    return pdf_path


def _dof_names(results_dir: Path, rows) -> tuple[str, ...] | None:
    """The DOF names of the first readable record of ``rows`` (for axis labels "... on z")."""
    for r in rows[:5]:
        try:
            meta = Record.read_meta(results_dir / "runs" / f"{_rid(r)}.npz")
        except RecordError:
            continue
        names = (meta.get("rig") or {}).get("dof_names")
        if names:
            return tuple(names)
    return None


def _grid_jobs(config, rows, roles, err_col, results_dir) -> list[FigJob]:
    """The heat maps of a two-key sweep.grid (:mod:`reports.grid`): per rig, the main metric
    over the two keys, a panel per controller (and case, and any other swept setting), at most
    :data:`reports.grid.MAX_HEAT_PANELS` a figure, one colour scale for the rig's figures."""
    from . import grid as G

    keys = G.grid_keys(config)
    if not keys or not err_col or any(k not in rows[0] for k in keys):
        return []
    mlabel, scale = metric_label(err_col)
    unit = mlabel.rsplit("(", 1)[-1].rstrip(")") if "(" in mlabel else ""
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    by_rig: dict[str, list[Mapping]] = {}
    for r in rows:
        rig = str(r.get(roles["rig"]) or "rig") if roles["rig"] else "rig"
        by_rig.setdefault(rig, []).append(r)
    jobs = []
    for rig, rrows in by_rig.items():
        others = [
            p
            for p in roles["params"]
            if p not in keys
            and p.lower() not in ("seed", "case")
            and len({repr(r.get(p)) for r in rrows}) > 1
            and not (case_k and C._lockstep(rrows, case_k, p))
            and not any(C._lockstep(rrows, k, p) for k in keys)
        ]
        groups = ([case_k] if case_k and len({r.get(case_k) for r in rrows}) > 1 else []) + others
        payload = G.heatmap_payload(
            rrows,
            keys,
            (err_col, mlabel, scale),
            label_key=roles["label"],
            status_key=roles["status"],
            group_keys=groups,
            dof_names=_dof_names(results_dir, rrows),
        )
        if payload is None:
            continue
        vals = [v for p in payload["panels"] for row in p["values"] for v in row]
        fin = [v for v in vals if math.isfinite(v)]
        payload["range"] = [min(fin), max(fin)] if fin else None
        chunks = [
            payload["panels"][k : k + G.MAX_HEAT_PANELS]
            for k in range(0, len(payload["panels"]), G.MAX_HEAT_PANELS)
        ]
        for n, chunk in enumerate(chunks):
            part = {**payload, "panels": chunk}
            name = f"heatmap_{_slug(rig)}" + (f"_{n + 1}" if len(chunks) > 1 else "")
            jobs.append(
                FigJob(
                    name,
                    _heatmap_caption(rig, part, len(by_rig) > 1),
                    "glance",
                    "heatmap",
                    part,
                    lead=G.grid_sentences(part, unit),
                    lead_what=(
                        f"{mlabel.split(' (')[0]} over {part['x']['words']} and "
                        f"{part['y']['words']}"
                        + (f" on the {rig.replace('_', '-')} rig" if len(by_rig) > 1 else "")
                    ),
                )
            )
    return jobs


def _heatmap_caption(rig: str, payload: Mapping, name_rig: bool) -> str:
    """What the heat map shows, its scales, and the runs drawn as failed (by status)."""
    from . import grid as G

    ax_x, ax_y, met = payload["x"], payload["y"], payload["metric"]

    def axis(a, where: str) -> str:
        how = [a["unit"]] if a["unit"] and a["numeric"] else []
        how += ["log axis"] if a["scale"] == "log" else []
        how += ["cells evenly spaced"] if a["scale"] == "category" and a["numeric"] else []
        return f"{a['words']} ({', '.join([*how, where])})"

    failed: dict[str, int] = {}
    missing = 0
    for p in payload["panels"]:
        for srow, nrow in zip(p["status"], p["runs"], strict=True):
            for st, n in zip(srow, nrow, strict=True):
                if st == "":
                    missing += 1
                elif st != "ok":
                    failed[st] = failed.get(st, 0) + n
    rng = payload.get("range")
    log = bool(rng and rng[0] > 0 and rng[1] / rng[0] >= G.LOG_COLOR_SPAN)
    text = (
        ("" if not name_rig else f"{rig.replace('_', '-')} rig: ")
        + f"{met['label']} over {axis(ax_x, 'across')} and {axis(ax_y, 'up')}, a panel "
        f"per {' and '.join(['controller', *payload.get('split', [])])}, on one colour scale"
        + (" (logarithmic: the values span a factor of more than 100)" if log else "")
        + "; dark is low."
        + (
            f" Each cell is the mean of its {payload['seeds']} seeds."
            if payload["seeds"] > 1
            else " Each cell is one run."
        )
    )
    if failed:
        text += (
            " Grey, hatched: runs that did not finish ("
            + ", ".join(
                f"{st.replace('+', ' / ')}: {n} run{'s' * (n != 1)}" for st, n in failed.items()
            )
            + "), not coloured by what they measured until they stopped."
        )
    if missing:
        text += f" White: no run at that point ({missing} cell{'s' * (missing != 1)})."
    if payload.get("unswept"):
        text += f" Not swept over both keys, so not drawn: {', '.join(payload['unswept'])}."
    return text


def _picks_note(all_panels, panels, roles, metric: str | None, heat: bool) -> str:
    """Which grid points the per-point figures show and by which rule (:func:`panel_picks`)."""
    from . import grid as G

    ref = _reference_label(next(iter(all_panels.values())))
    words = f"{metric_label(metric)[0].split(' (')[0]} of {ref}" if metric else "metric"
    return (
        f"The grid has {len(all_panels)} points; the per-point figures show {len(panels)} of "
        f"them, picked as {G.pick_rule(words, len(roles.get('panel_params') or []))} (each "
        "caption names the rule that picked its point). "
        + ("The heat map has every point, and the" if heat else "The")
        + " results tables in the appendix have every run."
    )


def _robustness_jobs(config, rows, panels, results_dir) -> list[FigJob]:
    """A study sweeping ``effects.*`` (reports/robustness.py): each metric against each
    effect's level per controller, at a glance; the motor torque index (the paper's Figs. 6,
    9, 12) of the panels whose plant has a drive."""
    from . import robustness as RB

    cases = (config.get("sweep") or {}).get("cases")
    if not RB.sweeps_effects(cases):
        return []
    fams = [vars(f) for f in RB.effect_families(cases)]
    jobs = []
    for m in RB.ROBUSTNESS_METRICS:
        vals = {_f(r.get(m)) for r in rows} - {math.nan}
        if len({v for v in vals if not math.isnan(v)}) < 2:
            continue  # the same for every run: the tables say it
        jobs.append(FigJob(
            f"robustness_{m}", f"{RB.metric_label(m)} against each effect's level (off: the "
            "ideal rig), one line per controller; a cross is a run that stopped (diverged, "
            "hit the tension floor) at what it measured until then." + _na_note(rows, m),
            "glance", "robustness",
            {"rows": [dict(r) for r in rows], "metric": m, "families": fams},
        ))  # fmt: skip
    drive: dict[str, dict[str, str]] = {}  # per case and rig (not the panels: capped)
    for r in rows:
        if not math.isnan(_f(r.get("torque_index_max"))):
            where = f"{r.get('case', '')} {r.get('rig', '')}".strip()
            runs = drive.setdefault(where, {})
            if len(runs) < COMPARE_LABELS:
                runs[str(r.get("label"))] = str(results_dir / "runs" / f"{_rid(r)}.npz")
    for where, runs in list(drive.items())[:MAX_PANELS]:
        jobs.append(FigJob(
            f"torque_index_{_slug(where)}", f"{where}: motor torque index (% of the rated "
            "torque) as the winches delivered it.", "paper", "torque_index", {"runs": runs},
        ))  # fmt: skip
    return jobs


def _has_envelope(row: Mapping) -> bool:
    """Whether a run kept an envelope (its envelope metric applies: a number, not empty)."""
    return _is_num(row.get("env_outside_time"))


def _binds_clause(limits: Sequence[str]) -> str:
    """ " and the intervals <a limit of the study's kinds binds>" ("" for a study without)."""
    words = binding_words(limits)
    return f" and the intervals {words}" if words else ""


def _na_note(rows, col: str) -> str:
    """A caption's note naming the controllers a metric does not apply to ("" if none)."""
    need = applies_to(col)
    if need is None:
        return ""
    has = {str(r.get("label")) for r in rows if not math.isnan(_f(r.get(col)))}
    na = [lab for lab in dict.fromkeys(str(r.get("label")) for r in rows) if lab not in has]
    return f" n/a (no line) for {', '.join(na)}: the metric needs {need}." if na else ""


def _lab(r: Mapping, roles) -> str:
    k = roles["label"]
    return str(r.get(k) or "run") if k else "run"


def _rid(r: Mapping) -> str:
    return str(r.get("id") or r.get("run_id") or "")


def _glance_columns(rows, claims) -> tuple[str | None, str | None]:
    """The max-error and return-time columns the at-a-glance figures show: the claims'
    metrics, else the DOF with the largest max error."""
    names = set(rows[0])
    err = next((c.claim.metric for c in claims if c.claim.metric.startswith("max_err")), None)
    settle = next((c.claim.metric for c in claims if c.claim.metric.startswith("settle")), None)
    if err is None:
        cands = [n for n in names if n.startswith("max_err_")]
        if cands:
            err = max(sorted(cands), key=lambda n: np.nanmax([_f(r.get(n)) for r in rows] + [0]))
    if settle is None and err is not None and f"settle_{err[8:]}" in names:
        settle = f"settle_{err[8:]}"
    return err, settle


def _f(v) -> float:
    return float(v) if _is_num(v) else math.nan


# ---------------------------------------------------------------------------- what to draw
def _featured(labels: list[str], ref: str, wanted: Sequence[str]) -> list[str]:
    """The reference, then the labels the claims compare it with (in summary order), then the
    rest: the order in which the paper-style figures take controllers."""
    import fnmatch

    hit = [lab for lab in labels if lab != ref and any(fnmatch.fnmatchcase(lab, p) for p in wanted)]
    return [ref, *hit, *[lab for lab in labels if lab != ref and lab not in hit]]


def _has_angles(paths) -> bool:
    """Whether the first readable record among ``paths`` has an angle DOF (its rig's units,
    :func:`study.core.bands.rotational`): the captions then name the band in radians too."""
    for p in paths:
        try:
            meta = Record.read_meta(p)
        except RecordError:  # a missing or unreadable record: its figure says so, not the caption
            continue
        n = len(((meta.get("rig") or {}).get("dof_names")) or ())
        return bool(rotational(meta, n).any())
    return False


def _plan(
    results_dir,
    rows,
    roles,
    panels,
    palette,
    band,
    err_col,
    settle_col,
    claims=(),
    band_angle=BAND_ANGLE,
    *,
    picks: Mapping[str, Sequence[str]] | None = None,
    limits: Sequence[str] = LIMIT_KINDS,
) -> list[FigJob]:
    """The figures of the report, in order; ``limits`` are the limit kinds the study sets
    (:func:`reports.studyfacts.limit_kinds`): the captions name only those."""
    jobs: list[FigJob] = []
    metrics = _glance_metrics(err_col, settle_col)
    runs_dir = results_dir / "runs"
    picks = picks or {}

    def _title(pname: str) -> str:  # the panel's name, and the rule that picked it if one did
        why = picks.get(pname)
        return _panel_title(pname) + (f" (picked as {' and '.join(why)})" if why else "")

    def path(r):
        return str(runs_dir / f"{_rid(r)}.npz")

    refs = {}
    for pname, labels in panels.items():
        ref = _reference_label(labels)
        refs[pname] = ref
        order = [ref] + [lab for lab in labels if lab != ref]
        words = band_words(band, band_angle, _has_angles(path(r) for r in labels.values()))
        # Only the metrics some controller has a value of get a panel (plot_glance drops the
        # others); the caption says why one is missing.
        shown = [m for m in metrics if any(_is_num(r.get(m[0])) for r in labels.values())]
        gone = [m for m in metrics if m not in shown]
        shown = shown or metrics[:1]
        if metrics:
            jobs.append(
                FigJob(
                    f"glance_{_slug(pname)}",
                    f"{_title(pname)}: every controller's {shown[0][1].split(' (')[0]}"
                    + (f" and {shown[1][1].split(' (')[0]}" if len(shown) > 1 else "")
                    + f", against {ref} (dashed line; the differences to it are printed, blue "
                    f"where {ref} is better)."
                    + (
                        f" Return time: from when |e| stays within the {words} band; open "
                        "marker: never back."
                        if len(shown) > 1
                        else ""
                    )
                    + (
                        f" No controller is back within the {words} band for good in this "
                        "case (no return-time panel)."
                        if gone and gone[0][0] == settle_col
                        else ""
                    )
                    + _unfinished(labels, roles),
                    "glance",
                    "glance",
                    {
                        "runs": [(lab, dict(labels[lab])) for lab in order],
                        "metrics": metrics,
                        "reference": ref,
                    },
                )
            )
    trends = _trend_jobs(claims)
    heads = _headroom_jobs(rows, roles, panels, refs, err_col, settle_col)
    if heads:  # the map answers first; the per-point dot charts go to the appendix
        for j in jobs:
            j.section = "appendix"
    jobs = trends + heads + jobs
    jobs += _sweep_jobs(rows, roles, panels, refs, metrics)
    wanted = [p for c in claims for p in c.claim.against]
    for pname, labels in panels.items():
        ref = refs[pname]
        group = _featured(list(labels), ref, wanted)[:COMPARE_LABELS]
        runs = {lab: path(labels[lab]) for lab in group}
        rest = len(labels) - len(group)
        words = band_words(band, band_angle, _has_angles(runs.values()))
        shown = f" The other {rest} controllers are in the at-a-glance figure." if rest else ""
        jobs.append(
            FigJob(
                f"compare_{_slug(pname)}",
                f"{_title(pname)}: trajectories against the target"
                + (f", with the envelope band of {ref}" if _has_envelope(labels[ref]) else "")
                + f" (left), and tracking errors with the instants each is back within the "
                f"{words} band" + _binds_clause(limits) + f" (right), "
                f"{', '.join(group)}.{shown}" + _unfinished({g: labels[g] for g in group}, roles),
                "paper",
                "compare",
                {"runs": runs, "band": band, "band_angle": band_angle},
            )
        )
        tgroup = group[:TENSION_LABELS]
        jobs.append(
            FigJob(
                f"tensions_{_slug(pname)}",
                f"{_title(pname)}: cable tensions of {', '.join(tgroup)}.",
                "paper",
                "tensions",
                {"runs": {lab: path(labels[lab]) for lab in tgroup}},
            )
        )
    rigs: dict[str, tuple[str, str, str]] = {}  # rig -> (panel, reference label, record)
    for pname, labels in panels.items():
        group = _featured(list(labels), refs[pname], wanted)[:COMPARE_LABELS]
        jobs.append(
            FigJob(
                f"control_input_{_slug(pname)}",
                f"{_title(pname)}: generalised force delivered (and commanded, where it differs)"
                + (" against the box" if "box" in limits else "")
                + f", {', '.join(group)}.",
                "appendix",
                "control_input",
                {"runs": {lab: path(labels[lab]) for lab in group}},
            )
        )
        rig = str(next(iter(labels.values())).get(roles["rig"])) if roles["rig"] else ""
        if rig not in rigs:
            rigs[rig] = (pname, refs[pname], path(labels[refs[pname]]))
    if len(rigs) == 1:
        ((rig, (pname, lab, rec)),) = rigs.items()
        jobs.append(
            FigJob(
                f"rig_{_slug(pname)}",
                f"{_title(pname)}: the {rig.replace('_', '-')} rig and {lab}'s path.",
                "appendix",
                "rig",
                {"runs": {lab: rec}},
            )
        )
    elif rigs:  # one figure, a panel per rig (each drawn in its own case's first panel)
        jobs.append(
            FigJob(
                "rigs",
                "The rigs, each with the reference controller's path in its first case: "
                + "; ".join(
                    f"({chr(97 + i)}) {_title(p)}, {lab}"
                    for i, (p, lab, _) in enumerate(rigs.values())
                )
                + ".",
                "appendix",
                "rigs",
                {
                    "groups": {
                        f"{rig.replace('_', '-')} rig": {lab: rec}
                        for rig, (_, lab, rec) in rigs.items()
                    }
                },
            )
        )
    first_panel = next(iter(panels.values()), {})
    if first_panel:
        jobs.append(
            FigJob(
                "solve_times",
                "Controller step time (wall time of each control step), distribution per "
                f"controller, in {_title(next(iter(panels)))}. A controller that ran as the "
                "compiled law is not timed step by step: its dashed line is the kernel's wall "
                "time per control step.",
                "appendix",
                "solve_times",
                {"runs": {lab: path(r) for lab, r in first_panel.items()}},
            )
        )
    return jobs


#: Panels per trend figure at most (the rest on the next one).
MAX_TREND_PANELS = 9

_METRIC_WORDS = {
    "max_err": "max |e_{}|",
    "rms_err": "rms e_{}",
    "settle": "back within the band, {}",
    "iae": "IAE {}",
}


def metric_label(col: str) -> tuple[str, float]:
    """A summary column as an axis label with its display unit, and the scale to it:
    ``max_err_z`` -> ("max |e_z| (mm)", 1000.0)."""
    unit = C.metric_unit(col)
    scale, shown = (1e3, "mm") if unit == "m" else (1.0, unit)
    words = col.replace("_", " ")
    for head, fmt in _METRIC_WORDS.items():
        if col.startswith(head + "_"):
            words = fmt.format(col[len(head) + 1 :])
    if col == "tension_rate_max":
        words = "max tension rate"
    elif col == "env_outside_time":
        words = "time outside the envelope"
    elif col.startswith("tension_max_"):
        words = f"max tension, cable {col[12:]}"
    elif col.startswith("tension_mean_"):
        words = f"mean tension, cable {col[13:]}"
    return (f"{words} ({shown})" if shown else words), scale


def _trend_jobs(claims) -> list[FigJob]:
    """The trend claims as figures: per claim and setting one panel, the metric along the
    claim's cases, each step coloured by its outcome."""
    panels = []
    for res in claims:
        c = res.claim
        if c.kind != "trend":
            continue
        steps = [f"{a} \u2192 {b}" for a, b in zip(c.over[:-1], c.over[1:], strict=True)]
        ylabel, scale = metric_label(c.metric)
        groups: dict[tuple[str, str], dict[str, C.Comparison]] = {}
        for x in res.comparisons:
            groups.setdefault((x.case, x.setting), {})[x.other] = x
        for (where, setting), by_step in groups.items():
            vals = [math.nan] * len(c.over)
            outs = []
            for i, st in enumerate(steps):
                x = by_step.get(st)
                outs.append(x.outcome if x else C.MISSING)
                if x is None:
                    continue
                for j, v in ((i, x.subject_value), (i + 1, x.other_value)):
                    if not math.isnan(v):
                        vals[j] = v * scale if math.isfinite(v) else math.inf
            if all(math.isnan(v) for v in vals):
                continue
            panels.append(
                {
                    "title": c.name,
                    "setting": ", ".join(t for t in (where, setting) if t),
                    # the widest margin of practical equivalence of the panel's steps
                    "tolerance": max(
                        (x.within for x in by_step.values() if math.isfinite(x.within)),
                        default=0.0,
                    )
                    * scale,
                    "ylabel": ylabel,
                    "cases": list(c.over),
                    "values": vals,
                    "outcomes": outs,
                }
            )
    jobs = []
    for k in range(0, len(panels), MAX_TREND_PANELS):
        part = f"_{k // MAX_TREND_PANELS + 1}" if len(panels) > MAX_TREND_PANELS else ""
        jobs.append(
            FigJob(
                f"trends{part}",
                "The study's trend claims: per claim (and setting) the metric along the claim's "
                "cases, in order; a blue step goes the claimed way, a vermillion one against "
                "it, a grey one is a tie (within the claim's margin) or has no value. Open "
                "marker: never back within the band.",
                "glance",
                "trend",
                {"claims": panels[k : k + MAX_TREND_PANELS]},
            )
        )
    return jobs


def _glance_metrics(err_col, settle_col) -> list:
    out = []
    if err_col:
        d = err_col[8:]
        out.append((err_col, f"max |e_{d}| (mm)", 1e3, "mm"))
    if settle_col:
        d = settle_col[7:]
        out.append((settle_col, f"return time, {d} (s)", 1.0, "s"))
    return out


def _unfinished(labels: Mapping[str, Mapping], roles) -> str:
    """A caption's note on the runs of a panel that did not finish (their values are what
    they measured until they stopped), or ""."""
    st = roles["status"]
    if not st:
        return ""
    bad: dict[str, list[str]] = {}
    for lab, r in labels.items():
        s = str(r.get(st) or "ok")
        if s != "ok":
            bad.setdefault(s, []).append(lab)
    if not bad:
        return ""
    return (
        " Did not finish: "
        + "; ".join(f"{', '.join(labs)} ({s})" for s, labs in bad.items())
        + ", drawn with what they measured until they stopped."
    )


def _panel_title(pname: str) -> str:
    """A panel's name for captions (:func:`_title`)."""
    return _title(pname)


def _title(pname: str) -> str:
    """A panel's name for captions: ``four_cable/four_printed`` -> ``four_printed
    (four-cable rig)``; ``two_cable upper=[null, 29.42]`` -> ``two-cable rig,
    upper=[null, 29.42]``."""
    head, _, grid = pname.partition(" ")
    rig, _, case = head.partition("/")
    rig = f"{rig.replace('_', '-')} rig"
    text = f"{case} ({rig})" if case else rig
    return f"{text}, {grid}" if grid else text


def _x_values(vals: list) -> tuple[list[float], str, bool]:
    """Numbers to plot a swept column against: the values themselves, the one element that
    varies of list values (``[null, 29.42]`` -> 29.42), else positions 0, 1, ...

    Returns (xs, suffix for the axis label, numeric)."""
    if all(_is_num(v) for v in vals):
        return [float(v) for v in vals], "", True
    parsed = []
    for v in vals:
        try:
            parsed.append(json.loads(v) if isinstance(v, str) else v)
        except (TypeError, ValueError):
            parsed.append(None)
    if all(isinstance(p, list) for p in parsed) and len({len(p) for p in parsed}) == 1:
        n = len(parsed[0])
        moving = [i for i in range(n) if len({repr(p[i]) for p in parsed}) > 1]
        if len(moving) == 1 and all(_is_num(p[moving[0]]) for p in parsed):
            i = moving[0]
            return [float(p[i]) for p in parsed], f"[{i}]", True
    order = list(dict.fromkeys(repr(v) for v in vals))
    return [float(order.index(repr(v))) for v in vals], "", False


def _sweep_jobs(rows, roles, panels, refs, metrics) -> list[FigJob]:
    """One figure per sweep axis (a controller's own sweep, or a grid) and panel: the swept
    controllers' metrics against the swept value (:func:`reports.figures.plot_sweep_metrics`,
    one panel per metric that has a value), the reference controller as a dashed line."""
    if not metrics:
        return []
    from .labels import human_label

    lab_k = roles["label"]
    params = [
        p
        for p in roles["params"]
        if p.lower() not in ("case", "seed") and p not in roles["panel_params"]
    ]
    by_panel: dict[str, list[Mapping]] = {}
    for r in rows:
        by_panel.setdefault(_panel_key(r, roles), []).append(r)
    cols = [m[0] for m in metrics]
    jobs = []
    for pname in panels:
        prows = by_panel.get(pname, [])
        ref = refs[pname]
        for (xkey, moving), swept in sweep_axes(prows, params, lab_k).items():
            points, logx, suffix, numeric = [], True, "", True
            for lab, (xcol, group, varying) in swept.items():
                rl = [r for r in prows if _lab(r, roles) == lab]
                others = [c for c in varying if c not in group]
                sel = [r for r in rl if all(repr(r.get(c)) == repr(rl[0].get(c)) for c in others)]
                xs, suffix, numeric = _x_values([r.get(xcol) for r in sel])
                if not numeric:  # categories: the values themselves, in the study's order
                    xs = [_parsed(r.get(xcol)) for r in sel]
                for x, r in zip(xs, sel, strict=True):
                    points.append({"label": lab, "x": x, **{c: _f(r.get(c)) for c in cols}})
                logx &= numeric and min(xs) > 0 and max(xs) / min(xs) >= 50
            ref_row = None
            if ref not in swept:  # the reference is swept itself: no separate line
                ref_row = next((r for r in prows if _lab(r, roles) == ref), None)
            references = {ref: {c: _f(ref_row.get(c)) for c in cols}} if ref_row else {}
            try:
                xlabel = human_label(xkey) + suffix
            except Exception:  # a key the schema does not know: its last part
                xlabel = xkey.rsplit(".", 1)[-1] + suffix
            words = xlabel.split(" (")[0]
            if moving:
                xlabel += " (with " + ", ".join(m.rsplit(".", 1)[-1] for m in moving) + ")"
            swept_labels = list(swept)
            with_ = ", ".join(m.rsplit(".", 1)[-1] for m in moving)
            jobs.append(
                FigJob(
                    f"sweep_{_slug(xkey)}_{_slug(pname)}",
                    f"{_title(pname)}: {words[:1].lower() + words[1:]} swept for "
                    f"{', '.join(swept_labels)}"
                    + (f" (with {with_})" if moving else "")
                    + (f", against {ref} (dashed, not swept)" if references else "")
                    + ": "
                    + " and ".join(m[1] for m in metrics)
                    + ". A missing point: no value (e.g. never back within the band).",
                    "glance",
                    "sweep",
                    {
                        "rows": points,
                        "metrics": {m[0]: m[1] for m in metrics},
                        "scales": {m[0]: m[2] for m in metrics},
                        "references": references,
                        "xlabel": xlabel,
                        "logx": bool(logx),
                    },
                )
            )
    return jobs


def _parsed(v):
    """A summary cell as its value: JSON text (a list-valued key) parsed, else as it is."""
    if isinstance(v, str):
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def _headroom_jobs(rows, roles, panels, refs, err_col, settle_col) -> list[FigJob]:
    """The headroom map, when panels differ by the box's upper bound (a grid over it): per
    design (label) and headroom, the reference's margin on error and on return time."""
    box_keys = [p for p in roles["panel_params"] if p.startswith("limits.box")]
    if not box_keys or not err_col:
        return []
    if len(roles["panel_params"]) > 1:
        # A grid over the box and another key: the panels at one headroom differ in the other
        # key, so a column per headroom would mix them; the grid's heat map shows both.
        return []
    key = box_keys[0]
    by_rig: dict[str, list] = {}
    for pname, labels in panels.items():
        any_row = next(iter(labels.values()))
        rig = str(any_row.get(roles["rig"])) if roles["rig"] else "rig"
        by_rig.setdefault(rig, []).append((pname, labels))
    jobs = []
    for rig, plist in by_rig.items():
        ups = _x_values([next(iter(lb.values())).get(key) for _, lb in plist])
        if not ups[2] or len(plist) < 2:
            continue
        weight = _weight(rig)
        order = sorted(range(len(plist)), key=lambda i: ups[0][i])
        head = [round(ups[0][i] - weight, 4) for i in order]
        ref = refs[plist[0][0]]
        designs = [lab for lab in plist[0][1] if lab != ref]
        if not designs:  # one controller: nobody to place against the reference
            continue
        mets = [(err_col, "max |e| (ref. lower = better)", 1e3, "mm")]
        if settle_col:
            mets.append((settle_col, "return time (ref. sooner = better)", 1.0, "s"))
        margins = []
        for col, _, scale, _ in mets:
            m = np.full((len(designs), len(order)), np.nan)
            for j, i in enumerate(order):
                labels = plist[i][1]
                rv = _f(labels.get(ref, {}).get(col)) if ref in labels else math.nan
                for di, d in enumerate(designs):
                    if d in labels:
                        m[di, j] = (_f(labels[d].get(col)) - rv) * scale
            margins.append(m.tolist())
        jobs.append(
            FigJob(
                f"headroom_{_slug(rig)}",
                f"Headroom map, {rig.replace('_', '-')} rig: {ref}'s margin over each design "
                f"(positive, red: {ref} better; blue: the design better) on (a) max error and "
                f"(b) return time, against the box's upward headroom above the weight "
                f"({weight:.2f} N). A dash: no value (e.g. neither came back).",
                "glance",
                "headroom",
                {
                    "headroom": head,
                    "designs": designs,
                    "margins": margins,
                    "titles": [m[1] for m in mets],
                    "units": [m[3] for m in mets],
                    "reference": ref,
                },
            )
        )
    return jobs


def _weight(rig: str) -> float:
    """The weight m g (N) of a preset rig (the box's headroom is measured from it)."""
    try:
        from plants.presets import make_rig

        r = make_rig(rig)
        return float(r.mass * r.gravity)
    except Exception:  # a custom rig: headroom from 0
        return 0.0


# ---------------------------------------------------------------------------- drawing
def _draw_all(
    jobs: list[FigJob], folder: Path, colors: dict, n_jobs, say, formats=("svg",)
) -> list:
    """Draw every job into ``folder/<name>.svg`` (and the other ``formats``); returns
    [(number, why)] of those that failed (a figure that cannot be drawn is noted, it does not
    take the report down)."""
    n_jobs = n_jobs if n_jobs is not None else min(2, os.cpu_count() or 1)
    extra = tuple(f for f in formats if f != "svg")
    tasks = [(j.kind, j.payload, str(folder / f"{j.name}.svg"), colors, extra) for j in jobs]
    # Figures of the same runs (a panel's comparison, tensions and control input all start
    # with its reference run) are drawn together, so each record is read once.
    bundles: dict[str, list[int]] = {}
    for k, j in enumerate(jobs):
        runs = j.payload.get("runs")
        key = next(iter(runs.values())) if isinstance(runs, dict) and runs else j.name
        bundles.setdefault(key, []).append(k)
    failed = []
    done = 0

    def report(k, result):
        nonlocal done
        err, jobs[k].width = result
        done += 1
        if err:
            failed.append((jobs[k].number, err))
        if done % 5 == 0 or done == len(jobs):
            say(f"figures {done}/{len(jobs)}")

    if n_jobs > 1 and len(jobs) >= POOL_MIN and hasattr(os, "fork"):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # The biggest bundles (record figures) first; the summary figures fill the gaps.
        order = sorted(bundles.values(), key=len, reverse=True)
        with ProcessPoolExecutor(n_jobs, mp_context=mp.get_context("fork")) as pool:
            futs = [pool.submit(_draw_bundle, [tasks[k] for k in ks]) for ks in order]
            for ks, fut in zip(order, futs, strict=True):
                for k, result in zip(ks, fut.result(), strict=True):
                    report(k, result)
    else:
        for ks in bundles.values():
            for k, result in zip(ks, _draw_bundle([tasks[k] for k in ks]), strict=True):
                report(k, result)
    return sorted(failed)


def _draw_bundle(tasks: Sequence[tuple]) -> list[tuple[str, float]]:
    """:func:`_draw` each task, sharing the records they read."""
    cache: dict[str, Record] = {}
    return [_draw(*t, cache=cache) for t in tasks]


def figure_of(kind: str, payload: dict, colors: Sequence[str] = (), cache: dict | None = None):
    """The figure of one job (not written): what :func:`_draw` saves, and what the tests check
    against the figure rules.

    Parameters
    ----------
    kind : str
        A :class:`FigJob` kind ("glance", "sweep", "trend", "headroom", "heatmap", "compare",
        "tensions", "control_input", "rig", "solve_times").
    payload : dict
        The job's plain data.
    colors : sequence of str
        The report's controller labels (:class:`reports.style.Palette`: every figure agrees).
    cache : dict, optional
        Records already read, by path (filled as records are read); figures never modify them.

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    from . import figures as F
    from . import glance as G

    palette = Palette(colors)
    if kind == "glance":
        return G.plot_glance(
            payload["runs"], payload["metrics"], payload["reference"], palette=palette
        )
    if kind == "sweep":
        return F.plot_sweep_metrics(
            payload["rows"],
            "x",
            payload["metrics"],
            palette=palette,
            xlabel=payload["xlabel"],
            logx=payload["logx"],
            references=payload["references"],
            scales=payload["scales"],
        )
    if kind == "trend":
        return G.plot_trend(payload["claims"])
    if kind == "heatmap":
        from .grid import plot_grid_heatmap

        return plot_grid_heatmap(payload)
    if kind == "robustness":
        from .robustness import Family, plot_robustness

        fams = [Family(**f) for f in payload["families"]]
        return plot_robustness(payload["rows"], payload["metric"], fams, palette=palette)
    if kind == "headroom":
        return G.plot_headroom_map(
            payload["headroom"],
            payload["designs"],
            [np.asarray(m) for m in payload["margins"]],
            payload["titles"],
            payload["units"],
            payload["reference"],
        )
    cache = {} if cache is None else cache

    def load(path: str) -> Record:
        if path not in cache:
            cache[path] = Record.load(path)
        return cache[path]

    if kind == "rigs":
        groups = {
            name: {lab: load(p) for lab, p in runs.items()}
            for name, runs in payload["groups"].items()
        }
        return F.plot_rigs(groups, palette=palette)
    recs = {lab: load(p) for lab, p in payload["runs"].items()}
    if kind == "compare":
        bands = payload["band"], payload.get("band_angle", BAND_ANGLE)
        marks = {lab: F.recovery_instants(r, *bands) for lab, r in recs.items()}
        return F.plot_comparison(recs, marks=marks, palette=palette)
    if kind == "tensions":
        return F.plot_tensions(recs, palette=palette)
    if kind == "torque_index":
        return F.plot_torque_index(recs, palette=palette)
    if kind == "control_input":
        return F.plot_control_input(recs, palette=palette)
    if kind == "rig":
        ((_lab, rec),) = recs.items()
        return F.plot_rig(rec, palette=palette)
    if kind == "solve_times":
        return F.plot_solve_times(recs, palette=palette)
    raise ValueError(f"unknown figure kind {kind!r}")


def _draw(
    kind: str,
    payload: dict,
    path: str,
    colors: Sequence[str],
    extra: Sequence[str] = (),
    cache: dict | None = None,
) -> tuple[str, float]:
    """Draw one figure and write it (atomically) as SVG, and in each of the ``extra`` formats
    beside it (``png``, ``pdf``); returns ("" or why it failed, the figure's width in inches:
    the document prints it at that width)."""
    import io

    try:
        fig = figure_of(kind, payload, colors, cache)
        for fmt in ("svg", *extra):
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, **({"dpi": PNG_DPI} if fmt == "png" else {}))
            atomic_write(Path(path).with_suffix(f".{fmt}"), buf.getvalue())
        return "", float(fig.get_figwidth())
    except Exception as exc:  # one bad record or figure must not take the report down
        return f"{type(exc).__name__}: {exc}", 0.0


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
            rec = Record.load(results_dir / "runs" / f"{rid}.npz")
        except (OSError, ValueError):
            continue
        if F.timed_per_step(rec) is False:
            out.add(rid)
    return out


#: Controllers outside a sweep drawn as horizontal reference lines in its plot, at most.


def _strip_label(col: str, labels: set[str]) -> str:
    """A sweep column without its controller-label prefix (``MPC:controller.params.q_pos``)."""
    head, sep, tail = col.partition(":")
    return tail if sep and head in labels else col


def _lockstep(rows: list[Mapping], a: str, b: str) -> bool:
    """True when columns ``a`` and ``b`` determine each other over ``rows`` (a zip sweep)."""
    fwd: dict[str, str] = {}
    bwd: dict[str, str] = {}
    for r in rows:
        va, vb = repr(r.get(a)), repr(r.get(b))
        if fwd.setdefault(va, vb) != vb or bwd.setdefault(vb, va) != va:
            return False
    return True


def sweep_axes(rows: list[Mapping], params: list[str], lab_k: str | None) -> dict:
    """The sweeps of one panel's rows, per controller label.

    A label's swept columns are those that vary over its rows; columns that move in lock-step
    (a ``sweep.zip``) form one axis, plotted against its first numeric column. Columns aimed
    at one label (``LABEL:key``) are matched across labels by the key without the prefix.

    Returns
    -------
    dict
        ``(x key, (lock-step keys...)) -> {label: (x column, [the axis' columns])}``, with
        keys stripped of label prefixes; in first-seen order.
    """
    by_label: dict[str, list[Mapping]] = {}
    for r in rows:
        by_label.setdefault(str(r.get(lab_k) or "run") if lab_k else "run", []).append(r)
    labels = set(by_label)
    axes: dict[tuple, dict] = {}
    for lab, rl in by_label.items():
        varying = [p for p in params if len({repr(r.get(p)) for r in rl}) > 1]
        groups: list[list[str]] = []
        for c in varying:
            g = next((g for g in groups if _lockstep(rl, g[0], c)), None)
            if g is None:
                groups.append([c])
            else:
                g.append(c)
        for g in groups:
            x = next((c for c in g if len({r.get(c) for r in rl if _is_num(r.get(c))}) > 1), None)
            if x is None:  # no numeric column (a list-valued key): drawn by value, in order
                x = g[0]
            key = (
                _strip_label(x, labels),
                tuple(_strip_label(c, labels) for c in g if c != x),
            )
            axes.setdefault(key, {})[lab] = (x, g, varying)
    return axes


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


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
    return [*own, *figs, *tabs, *gifs]


# ---------------------------------------------------------------------------- the document
@dataclass
class _Context:
    name: str
    config: dict
    manifest: dict
    rows: list
    roles: dict
    claims: list
    figs: list[FigJob]
    tables: list
    notes: list[str]
    sentences: list[str]
    band: float
    err_col: str | None
    settle_col: str | None
    failed: set
    formats: tuple = ("svg",)
    #: Which grid points the per-point figures show, and why (a grid with too many points).
    glance_note: str = ""


def _meta_lines(ctx: _Context) -> list[str]:
    m = ctx.manifest
    stamp = m.get("ended") or m.get("finished") or ""
    lines = [
        f"Study {ctx.name}: {len(ctx.rows)} runs"
        + (f", results of {stamp}" if stamp else "")
        + f"; report made {time.strftime('%Y-%m-%d %H:%M')}"
    ]
    git = m.get("git") or {}
    if git.get("commit"):
        lines.append(
            f"code: commit {str(git['commit'])[:12]}"
            + (" (with uncommitted changes)" if git.get("dirty") else "")
        )
    counts: dict[str, int] = {}
    sk = ctx.roles["status"]
    for r in ctx.rows:
        counts[str(r.get(sk) or "ok") if sk else "ok"] = (
            counts.get(str(r.get(sk) or "ok") if sk else "ok", 0) + 1
        )
    lines.append("runs: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    return lines


def verdict_table(claims) -> tuple[list[str], list[list[str]]]:
    """The verdict table: claim | holds in k of n | where it holds | where it fails | margins."""
    headers = ["claim", "holds in", "where it holds", "where it fails", "margins"]
    rows = []
    for res in claims:
        s = C.summary_row(res)
        where_fail = s["fails"]
        if s["ties"]:
            where_fail += f". Ties: {s['ties']}"
        for key in ("missing", "no_value", "excluded"):
            if s[key]:
                where_fail += f". {key.replace('_', ' ').capitalize()}: {s[key]}"
        for key in ("failures_brief", "limits_brief"):  # the runs: cdr-study run's verdict
            if s[key]:
                where_fail += f". {s[key][0].upper()}{s[key][1:]}"
        if s["not_applicable"]:  # by the study's definition: no run of its own there
            where_fail += f". Not applicable (no run of its own): {s['not_applicable']}"
        rows.append([s["claim"], s["count"], s["holds"], where_fail, s["margins"]])
    return headers, rows


def _fmt_num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _describe_ref(ref) -> str:
    """A reference spec in a few words (per DOF for a stack)."""
    if not isinstance(ref, Mapping):
        return str(ref)
    kind = ref.get("kind")
    if kind == "stack":
        return "; ".join(_describe_ref(p) for p in ref.get("parts", []))
    if kind == "sum":
        return " + ".join(_describe_ref(p) for p in ref.get("parts", []))
    if kind == "sinusoid":
        return f"sine {ref.get('amplitude')} m at {ref.get('frequency')} Hz"
    if kind == "quintic":
        return (
            f"quintic {_fmt_num(ref.get('start'))} to {_fmt_num(ref.get('end'))} m "
            f"over {_fmt_num(ref.get('t0'))}-{_fmt_num(ref.get('t1'))} s"
        )
    if kind == "constant":
        return f"hold at {ref.get('position')} m"
    return str(kind)


def _box_text(box) -> str:
    if not isinstance(box, Mapping):
        return "none"
    lo, hi = box.get("lower") or [], box.get("upper") or []
    parts = []
    for i in range(max(len(lo), len(hi))):
        a = lo[i] if i < len(lo) else None
        b = hi[i] if i < len(hi) else None
        if a is None and b is None:
            continue
        parts.append(
            f"{_fmt_num(a) if a is not None else '-inf'} to "
            f"{_fmt_num(b) if b is not None else 'inf'} (DOF {i + 1})"
        )
    return "; ".join(parts) or "none"


def _tension_text(tl) -> str:
    """A tension limit in a few words: its bounds, or the torque and drum they come from."""
    if not isinstance(tl, Mapping):
        return "none"
    parts = []
    if tl.get("torque_max") is not None:
        parts.append(f"torque {_fmt_num(tl['torque_max'])} N m")
        if tl.get("drum_radius") is not None:
            parts.append(f"drum {_fmt_num(tl['drum_radius'])} m")
    for key in ("lower", "upper"):
        v = tl.get(key)
        if isinstance(v, int | float) or (isinstance(v, list) and v and not isinstance(v[0], list)):
            parts.append(f"{key} {_fmt_num(v)} N")
        elif v is not None:
            parts.append(f"{key} scheduled")
    if tl.get("battery"):
        volts = (tl["battery"] or {}).get("voltage") or []
        parts.append(
            f"battery {_fmt_num(volts[0])}-{_fmt_num(volts[-1])} V" if volts else "battery"
        )
    return ", ".join(parts) or "default"


def _effects_text(effects) -> str:
    """The realism effects a case switches on, each with its scalar settings (a few)."""
    if not isinstance(effects, Mapping):
        return "none"
    out = []
    for name, spec in effects.items():
        if spec in (None, [], {}):
            continue
        if isinstance(spec, Mapping):
            flat = dict(spec)
            for v in spec.values():  # one level down: the drive's winch and cable numbers
                if isinstance(v, Mapping):
                    flat.update(v)
            nums = [f"{k} {_fmt_num(v)}" for k, v in flat.items() if isinstance(v, int | float)]
            out.append(f"{name} ({', '.join(nums[:3])})" if nums else name)
        elif isinstance(spec, list):
            kinds = [str(d.get("kind")) for d in spec if isinstance(d, Mapping)]
            out.append(f"{name} ({', '.join(kinds)})" if kinds else name)
        else:
            out.append(f"{name} {_fmt_num(spec)}")
    return "; ".join(out) or "none"


#: Column widths of the case table, by header (a column the study lacks drops its width).
CASE_WIDTHS = {
    "case": "1fr",
    "rig": "0.8fr",
    "box on the generalised force (N)": "1.5fr",
    "headroom (N)": "0.8fr",
    "tension limit": "1.2fr",
    "effects": "2fr",
    "reference (per DOF)": "2.4fr",
    "duration (s)": "0.6fr",
    "hold": "0.6fr",
}


def case_table(config: Mapping) -> tuple[list[str], list[list[str]]]:
    """One line per case: rig, box (N), headroom above the weight (N), the tension limit and
    the realism effects, reference, duration, hold; the long values (references, boxes)
    appear here once, named by the case label. A column no case has a value of (a box, a
    tension limit, effects) is left out."""
    headers = list(CASE_WIDTHS)
    out = []
    for label, s in case_scenarios(config):
        rig = s.get("rig")
        rig = rig.get("preset", "custom") if isinstance(rig, Mapping) else str(rig)
        box = (s.get("limits") or {}).get("box")
        head = "-"
        if isinstance(box, Mapping) and box.get("upper"):
            up = [u for u in box["upper"] if u is not None]
            if up:
                head = f"{up[-1] - _weight(rig):+.3g}"
        out.append(
            [
                label,
                rig,
                _box_text(box),
                head,
                _tension_text((s.get("limits") or {}).get("tension")),
                _effects_text(s.get("effects")),
                _describe_ref(s.get("reference")),
                _fmt_num(s.get("duration")),
                str(s.get("hold", "tension")),
            ]
        )
    empty = {2: "none", 3: "-", 4: "none", 5: "none"}  # what a column without a value says
    for col in sorted(empty, reverse=True):
        if all(row[col] == empty[col] for row in out):
            del headers[col]
            for row in out:
                del row[col]
    return headers, out


def controller_table(config: Mapping) -> tuple[list[str], list[list[str]]]:
    """One line per controller: label, registry name, the parameters the study sets."""
    ctrls = config.get("controllers") or [((config.get("scenario") or {}).get("controller")) or {}]
    rows = []
    for c in ctrls:
        params = c.get("params") or {}
        ptxt = ", ".join(f"{k} {_fmt_num(v)}" for k, v in params.items())
        rows.append([str(c.get("label") or c.get("name")), str(c.get("name")), ptxt or "defaults"])
    return ["label", "controller", "parameters set by the study"], rows


def sweep_lines(config: Mapping) -> list[str]:
    sweep = config.get("sweep") or {}
    out = []
    for kind in ("grid", "zip"):
        for k, v in (sweep.get(kind) or {}).items():
            vals = ", ".join(C.fmt_value(x) if isinstance(x, float) else json.dumps(x) for x in v)
            out.append(f"{kind}: {k} = {vals}")
    return out


def panel_results_table(ctx: _Context, pname: str, prows: list) -> tuple[list, list]:
    """The results of one panel, <= 10 columns: controller, setting, status, then metrics."""
    roles = ctx.roles
    settings = C.case_setting_columns(prows, C.setting_columns(ctx.rows))
    names = set(prows[0])
    cols = []
    for want in (
        "max_err_x",
        "max_err_y",
        "max_err_z",
        "rms_err_z",
        "settle_z",
        "limit_time_z",
        "recovery_z",
        "env_outside_time",
        "tension_rate_max",
        "solve_median",
    ):
        if want in names and any(_is_num(r.get(want)) for r in prows):
            cols.append(want)
    cols = cols[:7]
    unit = {"m": ("mm", 1e3), "s": ("s", 1.0), "": ("", 1.0), "N": ("N", 1.0), "m s": ("m s", 1.0)}
    heads = []
    for c in cols:
        u = C.metric_unit(c)
        if c == "tension_rate_max":
            heads.append("max tension rate (N/s)")
            continue
        if c == "solve_median":
            heads.append("median step (ms)")
            continue
        du = unit.get(u, (u, 1.0))[0]
        heads.append(f"{c.replace('_', ' ')} ({du})" if du else c.replace("_", " "))
    headers = ["controller", "setting", "status", *heads]
    out = []
    for r in prows:
        cells = [
            _lab(r, roles),
            C.run_setting(r, settings) or "-",
            str(r.get(roles["status"]) or "ok") if roles["status"] else "ok",
        ]
        for c in cols:
            v = _f(r.get(c))
            if c == "solve_median":
                v *= 1e3
            elif C.metric_unit(c) == "m":
                v *= 1e3
            cells.append(cell_text(c, v, cells[2]))
        out.append(cells)
    return headers, out


def paper_rows(ctx: _Context) -> tuple[list[str], list[list[str]], list[str]]:
    tab = next(t for s, t in ctx.tables if s == "paper")
    ours = tab.headers.index("ours")
    if not any(r[ours] is not None for r in tab.rows):
        # Nothing of ours sits beside a printed number (another study than the paper's
        # scenarios): a table of "not comparable" lines would only be noise; leave it out.
        return tab.headers, [], tab.notes
    return tab.headers, [[tab.cell(v) for v in r] for r in tab.rows], tab.notes


def _document(ctx: _Context) -> tuple[Document, list[dict]]:
    cfg = ctx.config
    doc = Document(
        title=f"Study {ctx.name}", subtitle=str(cfg.get("description") or ""), meta=_meta_lines(ctx)
    )
    contents: list[dict] = []
    figs = {
        s: [j for j in ctx.figs if j.section == s and j.number not in ctx.failed]
        for s in ("glance", "paper", "appendix")
    }

    def add_fig(j: FigJob):
        if j.lead:  # what the figure shows, in numbers, before it
            doc.para(doc.ref(f"fig-{j.name}"), f" shows {j.lead_what}:", raw=[True, False])
            doc.bullets(j.lead)
        width = f"{min(j.width, 6.7):.2f}in" if j.width else "100%"
        doc.figure(f"figures/{j.name}.svg", j.caption, f"fig-{j.name}", width=width)
        contents.append(
            {
                "kind": "figure",
                "name": j.name,
                "title": j.caption,
                "file": f"figures/{j.name}.svg",
                "files": [f"figures/{j.name}.{fmt}" for fmt in ctx.formats],
            }
        )

    def add_table(headers, rows, caption, name, **kw):
        doc.table(headers, rows, caption, name, **kw)
        contents.append({"kind": "table", "name": name, "title": caption})

    # 1. Verdict
    doc.heading("Verdict", label="sec-verdict")
    contents.append({"kind": "section", "name": "verdict", "title": "Verdict"})
    if ctx.claims:
        h, rows = verdict_table(ctx.claims)
        doc.para(
            "The claims this study states, evaluated per case and per setting from "
            "summary.csv; margins are signed so that a positive margin favours the claim, "
            "and margins within the claim's margin of practical equivalence count as ties. A "
            "run that failed (diverged, hit the floor, a fault) loses its comparisons; a "
            "comparison is missing when a run it needs is absent; it is not applicable, and "
            "not counted, "
            "when the study gives the controller no run of its own in that case (its run "
            "there is another case's: the case changes nothing it sees). The figures of ",
            doc.ref("sec-glance"),
            " show the numbers behind it.",
            raw=[False, True, False],
        )
        add_table(
            h,
            rows,
            "Verdict of the study's claims.",
            "tab-verdict",
            widths=["1.3fr", "0.7fr", "2fr", "2fr", "1.1fr"],
            size="7.5pt",
        )
    else:
        doc.para(
            "This study states no claims (a claims: section in the study file lists "
            "the comparisons the report should evaluate first). In brief:"
        )
        doc.bullets(ctx.sentences[:8])
    if ctx.notes:
        doc.bullets(ctx.notes)
    # 2. Setup
    doc.heading("Setup", label="sec-setup")
    contents.append({"kind": "section", "name": "setup", "title": "Setup"})
    h, rows = case_table(cfg)
    doc.para(
        "Every run is the scenario with one controller and one case; the cases differ as in ",
        doc.ref("tab-cases"),
        ", the controllers as in ",
        doc.ref("tab-controllers"),
        "."
        + (
            " Headroom: the box's upper bound on the last DOF minus the weight m g."
            if "headroom (N)" in h
            else ""
        ),
        raw=[False, True, False, True, False],
    )
    add_table(
        h,
        rows,
        "Cases (the long values are named by the case label from here on).",
        "tab-cases",
        widths=CASE_WIDTHS,
        size="7pt",
    )
    h, rows = controller_table(cfg)
    add_table(
        h,
        rows,
        "Controllers and the parameters the study sets (the rest are defaults).",
        "tab-controllers",
        widths={"parameters set by the study": "4fr"},
        size="7.5pt",
    )
    sl = sweep_lines(cfg)
    if sl:
        doc.para("Swept on top of the cases:")
        doc.bullets(sl)
    # 3. Results
    doc.heading("Results at a glance", label="sec-glance")
    contents.append({"kind": "section", "name": "glance", "title": "Results at a glance"})
    if figs["glance"]:
        heat = any(j.kind == "heatmap" for j in figs["glance"])
        doc.para(
            (
                "First the main metric over the whole grid of the sweep, a heat map; then "
                if heat
                else ""
            )  # fmt: skip
            + ("one figure per grid point shown" if heat else "One figure per case")
            + ": each controller's worst error and the time after which "
            "it stays back within the band, with the differences to the reference "
            "controller printed beside each dot; then each swept setting against the "
            "reference." + (f" {ctx.glance_note}" if ctx.glance_note else "")
        )
    for j in figs["glance"]:
        add_fig(j)
    paper = is_paper_study(cfg)
    title = "Paper-style figures" if paper else "Trajectories and tensions"
    doc.heading(title, label="sec-paper")
    contents.append({"kind": "section", "name": "paper", "title": title})
    doc.para(
        ("The analogues of the paper's Figs. 13-15: per" if paper else "Per")
        + " case the trajectories and errors of the reference controller and the first "
        "others, and their cable tensions."
    )
    for j in figs["paper"]:
        add_fig(j)
    # 4. Paper numbers
    h, rows, notes = paper_rows(ctx)
    if rows:
        doc.heading("Beside the paper's printed numbers", label="sec-numbers")
        contents.append(
            {"kind": "section", "name": "numbers", "title": "Beside the paper's numbers"}
        )
        add_table(
            h,
            rows,
            "Our results beside the paper's printed numbers.",
            "tab-paper",
            size="7pt",
            notes=notes,
        )
    # Appendix
    doc.appendix()
    doc.heading("Per-run figures", label="sec-app-figures")
    contents.append({"kind": "section", "name": "appendix-figures", "title": "Per-run figures"})
    for j in figs["appendix"]:
        add_fig(j)
    doc.heading("Results per case", label="sec-app-tables")
    contents.append({"kind": "section", "name": "appendix-tables", "title": "Results per case"})
    doc.para(
        "Every run of each case (errors in mm, times in s). The full tables, all columns, "
        "are tables/tracking.csv and tables/effort.csv beside this report."
    )
    by_panel: dict[str, list] = {}
    for r in ctx.rows:
        by_panel.setdefault(_panel_key(r, ctx.roles), []).append(r)
    for pname, prows in by_panel.items():
        h, rows = panel_results_table(ctx, pname, prows)
        add_table(h, rows, f"Results, {_title(pname)}.", f"tab-results-{_slug(pname)}", size="7pt")
    doc.heading("Resolved configuration", label="sec-app-config")
    contents.append({"kind": "section", "name": "config", "title": "Resolved configuration"})
    doc.raw_block(
        yaml.dump(cfg, Dumper=_NoAliases, sort_keys=False, default_flow_style=None, width=100)
        if cfg
        else "(no config.resolved.yaml in the results folder)"
    )
    return doc, contents


class _NoAliases(yaml.SafeDumper):
    """YAML without anchors and aliases (``*id001``): each value written where it applies."""

    def ignore_aliases(self, data) -> bool:
        return True


def _md_table(headers, rows) -> str:
    check_rows(headers, rows, "index.md table")
    esc = lambda s: str(s).replace("|", r"\|").replace("\n", " ")  # noqa: E731
    out = ["| " + " | ".join(map(esc, headers)) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _index(ctx: _Context, gifs) -> str:
    """The web view: the same sections, tables and figures as report.pdf."""
    out = [f"# Study {ctx.name}", "", str(ctx.config.get("description") or ""), ""]
    out += [f"*{m}*  " for m in _meta_lines(ctx)] + ["", "[report.pdf](report.pdf)", ""]
    out += ["## Verdict", ""]
    if ctx.claims:
        out += [_md_table(*verdict_table(ctx.claims))]
    else:
        out += [f"- {s}" for s in ctx.sentences[:8]] + [""]
    out += [f"- {n}" for n in ctx.notes]
    out += [
        "## Setup",
        "",
        _md_table(*case_table(ctx.config)),
        _md_table(*controller_table(ctx.config)),
    ]
    out += [f"- {s}" for s in sweep_lines(ctx.config)] + [""]
    n = 0
    for sec, title in (
        ("glance", "Results at a glance"),
        (
            "paper",
            "Paper-style figures" if is_paper_study(ctx.config) else "Trajectories and tensions",
        ),
        ("appendix", "Appendix: per-run figures"),
    ):
        out += [f"## {title}", ""]
        if sec == "glance" and ctx.glance_note:
            out += [ctx.glance_note, ""]
        for j in ctx.figs:
            if j.section != sec or j.number in ctx.failed:
                continue
            n += 1
            also = ", ".join(
                f"[{fmt.upper()}](figures/{j.name}.{fmt})" for fmt in ctx.formats if fmt != "svg"
            )
            if j.lead:
                out += [f"Figure {n} shows {j.lead_what}:", ""]
                out += [f"- {x}" for x in j.lead] + [""]
            out += [
                f"![Figure {n}](figures/{j.name}.svg)",
                "",
                f"**Figure {n}.** {j.caption}" + (f" ({also})" if also else ""),
                "",
            ]
    h, rows, notes = paper_rows(ctx)
    if rows:
        out += ["## Beside the paper's printed numbers", "", _md_table(h, rows)]
        out += [f"*{x}*" for x in notes] + [""]
    out += ["## Tables", ""]
    for slug, tab in ctx.tables:
        out.append(
            f"- {tab.title}: [Markdown](tables/{slug}.md), [CSV](tables/{slug}.csv), "
            f"[LaTeX](tables/{slug}.tex)"
        )
    if gifs:
        out += ["", "## Animations", ""] + [f"![{p.stem}]({p.name})" for p in gifs]
    return "\n".join(out) + "\n"
