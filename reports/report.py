"""The report of a results folder: figures (PNG + PDF), tables (Markdown, CSV, LaTeX),
``report.pdf`` and ``index.md``. The only module of :mod:`reports` that touches disk.

Input (as the study runner writes it)::

    RESULTS/config.resolved.yaml   the study (optional: a brief of it opens the PDF)
    RESULTS/manifest.json          (optional) run statuses, timing, versions
    RESULTS/summary.csv            one row per run: id, label, rig, status, swept keys, metrics
    RESULTS/runs/<id>.npz          one Record per run

Output, under ``RESULTS/report/``::

    report.pdf                     summary + config brief, the tables, every figure
    index.md                       the summary, links to the tables and every PNG
    contents.json                  the PDF's pages in order (kind, name, title)
    figures/<name>.png, .pdf       each figure (PNG at 200 dpi, vector PDF)
    tables/<name>.md, .csv, .tex   each table (LaTeX with booktabs)
    anim_<panel>.gif               with ``gif=True``: one small animation per panel

Which runs are drawn: the runs are grouped into *panels* by rig and sweep case; in each panel
the first run (in summary order) of each controller label is drawn. A panel with more than
:data:`MAX_LABELS` labels gets several comparison figures, each with the envelope controller
(the reference) and a share of the others, so every label is in one; the per-panel tension,
force and rig figures show the first share. Sweeps (grid keys, and ``sweep.zip`` keys moving in
lock-step, plotted against their first numeric key; keys aimed at one label ``LABEL:key``
matched across labels without the prefix) get sweep plots per panel: worst max error, return
time (``settle``) and recovery against the swept value, one line per swept controller, the
controllers outside the sweep as dashed reference lines (up to :data:`MAX_REFERENCE`; the
figure's caption names the ones left out).
"""

from __future__ import annotations

import json
import math
import re
import textwrap
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import matplotlib

from .errors import ReportError  # noqa: F401  (re-exported)

matplotlib.use("Agg")  # no display: the report only ever writes files

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from study.record import Record  # noqa: E402

from . import figures as F  # noqa: E402
from .style import DOUBLE, Palette, style  # noqa: E402
from .summary import summarise  # noqa: E402
from .tables import Table, classify_columns, paper_table, read_summary, results_tables  # noqa: E402

__all__ = ["make_report", "ReportError", "MAX_PANELS"]

#: Panels (rig x case) drawn at most; the rest are listed as left out (keeps reports quick).
MAX_PANELS = 8
#: Controllers per panel drawn at most.
MAX_LABELS = 6
#: Frames of each animation (``gif=True``): a few seconds of encoding per panel.
GIF_FRAMES = 40
#: Table rows per PDF page.
ROWS_PER_PAGE = 28


@dataclass
class _Entry:
    name: str
    title: str
    fig: Figure


def make_report(results_dir: Path | str, *, gif: bool = False) -> Path:
    """Write the report of a results folder; see the module docstring for what is written.

    Parameters
    ----------
    results_dir : path
        A study's results folder (holds ``summary.csv`` and ``runs/``).
    gif : bool
        Also write one small animation per panel (a few seconds each).

    Returns
    -------
    Path
        ``results_dir/report/report.pdf``.

    Raises
    ------
    ReportError
        When ``summary.csv`` is missing or empty.
    """
    results_dir = Path(results_dir)
    summary = results_dir / "summary.csv"
    if not summary.is_file():
        raise ReportError(f"{summary}: no summary.csv (is {results_dir} a results folder?)")
    rows = read_summary(summary)
    if not rows:
        raise ReportError(f"{summary}: no runs")
    out = results_dir / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    config = _read_yaml(results_dir / "config.resolved.yaml")
    manifest = _read_json(results_dir / "manifest.json")
    name = str(config.get("name") or manifest.get("study") or results_dir.name)
    band = float((config.get("metrics") or {}).get("band", 0.01))

    roles = classify_columns(rows)
    palette = Palette()
    for r in rows:  # colours in summary order, so every figure agrees
        palette(str(r.get(roles["label"], "run")))
    sentences = summarise(rows, band)
    tables = results_tables(rows) + [paper_table(rows)]
    panels, left_out = _panels(rows, roles)
    records, missing = _load(results_dir, panels)
    entries = _figures(panels, records, rows, roles, palette, band)

    contents = [
        {"kind": "summary", "name": "summary", "title": f"Study {name}"},
        {"kind": "config", "name": "config", "title": "Configuration"},
    ]
    slugs = ["tracking", "effort"][: len(tables) - 1] + ["paper"]
    if len(tables) - 1 > 2:  # results_tables grew: name the extra ones by title
        slugs = [_slug(t.title) for t in tables[:-1]] + ["paper"]
    tables = list(zip(slugs, tables, strict=True))
    for slug, tab in tables:
        (out / "tables" / f"{slug}.md").write_text(tab.to_markdown(), encoding="utf-8")
        (out / "tables" / f"{slug}.csv").write_text(tab.to_csv(), encoding="utf-8")
        (out / "tables" / f"{slug}.tex").write_text(tab.to_latex(f"tab:{slug}"), encoding="utf-8")
    notes = [f"Run {rid}: record not found or unreadable ({why})." for rid, why in missing]
    if left_out:
        notes.append(
            f"{len(left_out)} panel(s) not drawn (over {MAX_PANELS}): " + ", ".join(left_out) + "."
        )

    pdf_path = out / "report.pdf"
    with PdfPages(
        pdf_path,
        metadata={"Title": f"cdr-study report: {name}", "Subject": "Section IV-B comparison"},
    ) as pdf:
        pdf.savefig(
            _text_page(f"Study {name}", _summary_text(config, manifest, rows, sentences, notes))
        )
        pdf.savefig(
            _text_page("Configuration (resolved, in brief)", _config_brief(config), mono=True)
        )
        for slug, tab in tables:
            for k, page in enumerate(_table_pages(tab)):
                pdf.savefig(page)
                contents.append({"kind": "table", "name": slug, "page": k, "title": tab.title})
        for e in entries:
            e.fig.savefig(out / "figures" / f"{e.name}.png", dpi=200)
            # The layout is solved once (for the PNG); re-solving it for both PDFs would take
            # a third of the report's time and give the same positions.
            e.fig.set_layout_engine("none")
            e.fig.savefig(out / "figures" / f"{e.name}.pdf")
            pdf.savefig(e.fig)
            contents.append({"kind": "figure", "name": e.name, "title": e.title})
    gifs = _gifs(out, panels, records) if gif else []
    (out / "contents.json").write_text(json.dumps(contents, indent=1) + "\n", encoding="utf-8")
    (out / "index.md").write_text(
        _index(name, sentences, notes, tables, entries, gifs), encoding="utf-8"
    )
    return pdf_path


# ---------------------------------------------------------------------------- inputs
def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        return {}
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh)
    return doc if isinstance(doc, dict) else {}


def _read_json(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        return {}


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")[:40] or "x"


def _panel_key(r: Mapping, roles) -> str:
    rig_k = roles["rig"]
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    rig = str(r.get(rig_k) or "rig") if rig_k else "rig"
    case = str(r.get(case_k) or "") if case_k else ""
    return f"{rig}_{case}" if case else rig


def _panels(rows, roles) -> tuple[dict[str, dict[str, Mapping]], list[str]]:
    """``{panel name: {label: row}}``: per (rig, case), the first row of each label."""
    lab_k = roles["label"]
    panels: dict[str, dict[str, Mapping]] = {}
    for r in rows:
        labels = panels.setdefault(_panel_key(r, roles), {})
        labels.setdefault(str(r.get(lab_k) or "run") if lab_k else "run", r)
    names = list(panels)
    return {k: panels[k] for k in names[:MAX_PANELS]}, names[MAX_PANELS:]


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


# ---------------------------------------------------------------------------- figures
def _figures(panels, records, rows, roles, palette, band) -> list[_Entry]:
    entries: list[_Entry] = []
    all_solve: dict[str, list] = {}
    for pname, labels in panels.items():
        recs_all = _panel_records(labels, records)
        if not recs_all:
            continue
        title = pname.replace("_", " ")
        groups = label_groups(list(recs_all), first=_reference_label(labels))
        for k, group in enumerate(groups):
            recs = {lab: recs_all[lab] for lab in group}
            marks = {lab: F.recovery_instants(r, band) for lab, r in recs.items()}
            part = f" ({k + 1}/{len(groups)})" if len(groups) > 1 else ""
            entries.append(
                _Entry(
                    f"compare_{pname}" + (f"_{k + 1}" if k else ""),
                    f"{title}: controllers on the same axes{part}, trajectories and errors "
                    f"(recovery band {band:g} m)",
                    F.plot_comparison(recs, marks=marks, palette=palette),
                )
            )
        # The per-run figures below show the first group only (they grow with every line);
        # every label is in one of the comparison figures above.
        recs = {lab: recs_all[lab] for lab in groups[0]}
        shown = (
            f" (the first {len(recs)} of {len(recs_all)} controllers; all are in the "
            "comparison figures)"
            if len(groups) > 1
            else ""
        )
        for lab, rec in recs.items():
            entries.append(
                _Entry(
                    f"trajectory_{pname}_{_slug(lab)}",
                    f"{title}: {lab}, trajectory vs target",
                    F.plot_trajectory({lab: rec}, palette=palette),
                )
            )
        entries.append(
            _Entry(
                f"tensions_{pname}",
                f"{title}: cable tensions" + shown,
                F.plot_tensions(recs, palette=palette),
            )
        )
        if any(F.has_torque_index(r) for r in recs.values()):
            entries.append(
                _Entry(
                    f"torque_index_{pname}",
                    f"{title}: motor torque index" + shown,
                    F.plot_torque_index(recs, palette=palette),
                )
            )
        if any(
            np.isfinite(r.box_lower).any() or np.isfinite(r.box_upper).any() for r in recs.values()
        ):
            entries.append(
                _Entry(
                    f"control_input_{pname}",
                    f"{title}: generalised force and the box limits" + shown,
                    F.plot_control_input(recs, palette=palette),
                )
            )
        entries.append(
            _Entry(
                f"rig_{pname}",
                f"{title}: the rig and each controller's path" + shown,
                _rig_figure(recs, palette),
            )
        )
        for lab, rec in recs_all.items():
            all_solve.setdefault(lab, []).append(rec.solve_time)
    if all_solve:
        data = {lab: np.concatenate(v) for lab, v in all_solve.items()}
        entries.append(
            _Entry(
                "solve_times",
                "controller step time per controller",
                F.plot_solve_times(data, palette=palette),
            )
        )
    entries += _sweep_figures(rows, roles, palette)
    return entries


def _rig_figure(recs: dict[str, Record], palette: Palette) -> Figure:
    n = len(recs)
    with style():
        fig = Figure(figsize=(min(DOUBLE, 2.4 * n + 0.4), 2.6), layout="constrained")
        axes = fig.subplots(1, n, squeeze=False)[0]
        for ax, (lab, rec) in zip(axes, recs.items(), strict=True):
            F.plot_rig({lab: rec}[lab], ax=ax, palette=palette)
            ax.set_title(lab, loc="left", pad=2)
    return fig


#: Controllers outside a sweep drawn as horizontal reference lines in its plot, at most.
MAX_REFERENCE = 4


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
            if x is None:
                continue
            key = (
                _strip_label(x, labels),
                tuple(_strip_label(c, labels) for c in g if c != x),
            )
            axes.setdefault(key, {})[lab] = (x, g, varying)
    return axes


def _sweep_figures(rows, roles, palette) -> list[_Entry]:
    """Per panel (rig x case) and sweep axis: worst max error, return time and recovery
    against the swept value, one line per swept controller; the controllers the sweep does
    not touch as dashed horizontal lines (their single run), up to :data:`MAX_REFERENCE`."""
    from .summary import _worst_error, _worst_recovery

    err = [c for c in roles["metrics"] if c.kind == "max_error"]
    rec = [c for c in roles["metrics"] if c.kind == "recovery"]
    settle = [c for c in roles["metrics"] if c.kind == "settle"]
    params = [p for p in roles["params"] if p.lower() not in ("case", "seed")]
    lab_k = roles["label"]
    metrics = [("max_error", "worst max |e| (m)", lambda r: _worst_error(r, err))]
    if settle:
        metrics.append(
            ("settle", "back in band for good at (s)", lambda r: _worst_recovery(r, settle))
        )
    if rec:
        metrics.append(("recovery", "worst recovery (s)", lambda r: _worst_recovery(r, rec)))
    by_panel: dict[str, list[Mapping]] = {}
    for r in rows:
        by_panel.setdefault(_panel_key(r, roles), []).append(r)
    entries = []
    for pname, prows in list(by_panel.items())[:MAX_PANELS]:
        axes = sweep_axes(prows, params, lab_k)
        labels = list(dict.fromkeys(str(r.get(lab_k) or "run") if lab_k else "run" for r in prows))
        for (xkey, moving), swept in axes.items():
            derived = []
            for lab, (xcol, group, varying) in swept.items():
                rl = [r for r in prows if (str(r.get(lab_k) or "run") if lab_k else "run") == lab]
                # The label's other swept keys held at its first run's values: one line each.
                others = [c for c in varying if c not in group]
                sel = [r for r in rl if all(repr(r.get(c)) == repr(rl[0].get(c)) for c in others)]
                for r in sel:
                    derived.append(
                        {"label": lab, "x": r.get(xcol), **{m: f(r) for m, _, f in metrics}}
                    )
            refs = [lab for lab in labels if lab not in swept]
            drawn, left = refs[:MAX_REFERENCE], refs[MAX_REFERENCE:]
            first = {lab: next(r for r in prows if str(r.get(lab_k)) == lab) for lab in drawn}
            xs = [d["x"] for d in derived if _is_num(d["x"])]
            logx = bool(xs) and min(xs) > 0 and max(xs) / min(xs) >= 50
            short = ", ".join(m.rsplit(".", 1)[-1] for m in moving)
            xlabel = xkey.rsplit(".", 1)[-1] + (f" (with {short})" if moving else "")
            with style():
                fig = Figure(figsize=(DOUBLE, 2.4), layout="constrained")
                axs = fig.subplots(1, len(metrics), squeeze=False)[0]
                for ax, (m, ylabel, f) in zip(axs, metrics, strict=True):
                    F.plot_sweep(
                        derived,
                        "x",
                        m,
                        ax=ax,
                        palette=palette,
                        ylabel=ylabel,
                        xlabel=xlabel,
                        logx=logx,
                    )
                    for lab in drawn:
                        v = f(first[lab])
                        if math.isfinite(v):
                            line = ax.axhline(
                                v,
                                color=palette(lab),
                                linestyle="--",
                                linewidth=0.8,
                                label=f"{lab} (not swept)",
                            )
                            line.set_gid("reference")
                    if ax.get_legend() is not None:
                        ax.get_legend().remove()
                what = f"sweep of {xkey}" + (
                    f", {', '.join(moving)} in lock-step" if moving else ""
                )
                fig.suptitle(f"{pname.replace('_', ' ')}: {what}")
                handles, names = axs[0].get_legend_handles_labels()
                if handles:  # one legend for the row, below it
                    fig.legend(handles, names, loc="outside lower center", ncol=min(len(names), 4))
            note = f"swept for {', '.join(swept)}"
            if drawn:
                note += f"; dashed: {', '.join(drawn)} (not part of this sweep)"
            if left:
                note += f"; left out (not swept): {', '.join(left)}"
            entries.append(
                _Entry(
                    f"sweep_{_slug(xkey)}_{_slug(pname)}",
                    f"{pname.replace('_', ' ')}: max error and return time against {xkey} ({note})",
                    fig,
                )
            )
    return entries


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _gifs(out: Path, panels, records) -> list[Path]:
    from matplotlib.animation import PillowWriter

    paths = []
    for pname, labels in panels.items():
        recs = _panel_records(labels, records)
        if not recs:
            continue
        rec = next(iter(recs.values()))
        anim = F.animate_run(rec, frames=GIF_FRAMES)
        path = out / f"anim_{pname}.gif"
        anim.save(path, writer=PillowWriter(fps=12), dpi=100)
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------- pages
_PAGE = (8.5, 11.0)  # in, portrait letter
_LANDSCAPE = (11.0, 8.5)


def _text_page(title: str, text: str, mono: bool = False) -> Figure:
    fig = Figure(figsize=_PAGE)
    fig.text(0.07, 0.95, title, fontsize=14, weight="bold", va="top")
    fig.text(
        0.07,
        0.92,
        text,
        fontsize=7.5 if mono else 9,
        va="top",
        family="monospace" if mono else "serif",
        linespacing=1.35,
    )
    return fig


def _summary_text(config, manifest, rows, sentences, notes) -> str:
    lines = []
    if config.get("description"):
        lines += textwrap.wrap(str(config["description"]), 100) + [""]
    stamp = manifest.get("ended") or time.strftime("%Y-%m-%d %H:%M")
    lines.append(f"Results of {stamp}; report made {time.strftime('%Y-%m-%d %H:%M')}.")
    git = manifest.get("git") or {}
    if git.get("commit"):
        lines.append(
            f"Code: commit {str(git['commit'])[:12]}"
            + (" (uncommitted changes)" if git.get("dirty") else "")
        )
    lines += ["", "What the numbers say:", ""]
    for s in sentences:
        lines += textwrap.wrap(s, 100, initial_indent="- ", subsequent_indent="  ")
    if notes:
        lines += ["", "Notes:"]
        for s in notes:
            lines += textwrap.wrap(s, 100, initial_indent="- ", subsequent_indent="  ")
    lines += [
        "",
        "Definitions: max |e| = max |x - xd| per DOF; recovery = worst time, over the instants the",
        "limit stops binding, until the error is back within the band; "
        "at limit = time the delivered",
        "force differs from the commanded one. The paper's numbers are its envelope controller's.",
    ]
    return "\n".join(lines)


def _config_brief(config: Mapping, max_lines: int = 90) -> str:
    if not config:
        return "(no config.resolved.yaml in the results folder)"
    brief = {
        k: config[k]
        for k in ("name", "description", "scenario", "controllers", "sweep", "metrics")
        if k in config
    }
    text = yaml.safe_dump(brief, sort_keys=False, default_flow_style=None, width=110)
    lines = text.splitlines()
    if len(lines) > max_lines:
        lines = lines[:max_lines] + [
            f"... ({len(lines) - max_lines} more lines in config.resolved.yaml)"
        ]
    return "\n".join(line if len(line) <= 120 else line[:117] + "..." for line in lines)


def _table_pages(tab: Table) -> list[Figure]:
    pages = []
    chunks = [tab.rows[i : i + ROWS_PER_PAGE] for i in range(0, len(tab.rows), ROWS_PER_PAGE)]
    for k, chunk in enumerate(chunks or [[]]):
        fig = Figure(figsize=_LANDSCAPE)
        title = tab.title + (f" ({k + 1}/{len(chunks)})" if len(chunks) > 1 else "")
        fig.text(0.04, 0.95, title, fontsize=13, weight="bold", va="top")
        ax = fig.add_axes((0.03, 0.12, 0.94, 0.78))
        ax.axis("off")
        cells = [[tab.cell(v) for v in r] for r in chunk] or [["–"] * len(tab.headers)]
        headers = [textwrap.fill(h, 12) for h in tab.headers]
        # Columns as wide as their longest line (header lines count), filling the page width.
        longest = [
            max([len(line) for line in h.splitlines()] + [len(r[j]) for r in cells] + [4])
            for j, h in enumerate(headers)
        ]
        widths = [n / sum(longest) for n in longest]
        t = ax.table(
            cellText=cells,
            colLabels=headers,
            colWidths=widths,
            loc="upper center",
            cellLoc="center",
        )
        t.auto_set_font_size(False)
        t.set_fontsize(7 if len(tab.headers) > 10 else 8)
        t.scale(1.0, 1.35)
        for (r, _), cell in t.get_celld().items():
            cell.set_linewidth(0.3)
            if r == 0:
                cell.set_height(cell.get_height() * 2.2)
                cell.set_facecolor("#EEEEEE")
        if tab.notes:
            fig.text(
                0.04,
                0.06,
                "\n".join(textwrap.wrap(" ".join(tab.notes), 160)),
                fontsize=7,
                va="top",
                style="italic",
            )
        pages.append(fig)
    return pages


def _index(name, sentences, notes, tables, entries, gifs) -> str:
    out = [f"# Report: {name}", "", "[report.pdf](report.pdf)", "", "## Summary", ""]
    out += [f"- {s}" for s in sentences + notes]
    out += ["", "## Tables", ""]
    for slug, tab in tables:
        out.append(
            f"- {tab.title}: [Markdown](tables/{slug}.md), "
            f"[CSV](tables/{slug}.csv), [LaTeX](tables/{slug}.tex)"
        )
    out += ["", "## Figures", ""]
    for e in entries:
        out += [
            f"### {e.title}",
            "",
            f"![{e.title}](figures/{e.name}.png)",
            "",
            f"[PNG](figures/{e.name}.png) · [PDF](figures/{e.name}.pdf)",
            "",
        ]
    if gifs:
        out += ["## Animations", ""] + [f"![{p.stem}]({p.name})" for p in gifs] + [""]
    return "\n".join(out)
