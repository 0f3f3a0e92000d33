"""The report's document: its sections in order (verdict, setup, results at a glance,
paper-style figures, the paper's numbers, the appendix) for ``report.pdf``
(:class:`reports.document.Document`), from a :class:`_Context` of everything the report knows.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import yaml

from . import claims as C
from .applies import cell_text
from .document import Document
from .jobs import FigJob, _f, _is_num, _lab, _slug, _title, display_unit
from .panels import _panel_key
from .setup import CASE_WIDTHS, case_table, controller_table, sweep_lines, verdict_table
from .studyfacts import (
    is_paper_study,
)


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
    heads = []
    for c in cols:
        if c == "tension_rate_max":
            heads.append("max tension rate (N/s)")
            continue
        if c == "solve_median":
            heads.append("median step (ms)")
            continue
        du = display_unit(c)[0]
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
            v *= 1e3 if c == "solve_median" else display_unit(c)[1]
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
