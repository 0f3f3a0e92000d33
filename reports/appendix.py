"""The report's appendix: the per-run figures, the results of every run per panel (a table
of at most eleven columns each), and the resolved configuration.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import yaml

from . import claims as C
from .applies import NA, cell_text
from .jobs import _f, _is_num, _lab, _slug, _title, display_unit
from .panels import _panel_key

if TYPE_CHECKING:
    from .pages import _Context, _Pages


#: The results table's column of what the plant received outside its limits.
LEFT_LIMITS = "outside its limits: time (max excess)"


def left_limits_text(row) -> str:
    """A run's delivered force outside its box and tensions outside their bounds, from its
    summary row (``study/runs/excess.py``'s columns): ``"box 0.103 s (max 3.61e+03 N)"``,
    ``"0"`` where it kept every limit it has, ``n/a`` where it has none."""
    parts, has = [], False
    for kind, words in (("box", "box"), ("tension", "tensions")):
        t = _f(row.get(f"{kind}_excess_time"))
        if math.isnan(t):
            continue
        has = True
        if t > 0:
            prefix = f"{kind}_excess_max_"
            mx = max(
                (v for k, v in row.items() if k.startswith(prefix) and _is_num(v)), default=math.nan
            )
            big = f"{mx:.0f}" if abs(mx) >= 1e3 else f"{mx:.3g}"
            parts.append(f"{words} {t:.3g} s (max {big} N)")
    return "; ".join(parts) if parts else ("0" if has else NA)


def _left_words(ctx: _Context) -> str:
    """What the results tables' :data:`LEFT_LIMITS` column reads, naming only the limits the
    study's runs have ("" for a summary without the columns)."""
    has = {k for k in ("box", "tension") for r in ctx.rows if _is_num(r.get(f"{k}_excess_time"))}
    what = [
        w
        for k, w in (
            ("box", "the delivered force was outside the box"),
            ("tension", "the cables' tensions were outside their bounds"),
        )
        if k in has
    ]
    if not what:
        return ""
    driven = "tension" in has and any(r.get("slack_time") not in (None, "") for r in ctx.rows)
    return (
        f" Outside its limits: how long {' and '.join(what)}, and the largest excess (0: every "
        "limit kept"
        + (
            "; on winches the tensions leave their bounds in transients, a slack cable "
            "included, which the verdict does not count"
            if driven
            else ""
        )
        + ")."
    )


def panel_results_table(ctx: _Context, pname: str, prows: list) -> tuple[list, list]:
    """The results of one panel, <= 11 columns: controller, setting, status, then metrics,
    and where a run of it has a limit, what the plant received outside it
    (:func:`left_limits_text`)."""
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
    limited = any(
        _is_num(r.get(k)) for r in prows for k in ("box_excess_time", "tension_excess_time")
    )
    headers = ["controller", "setting", "status", *heads] + [LEFT_LIMITS] * limited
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
            cells.append(cell_text(c, v, cells[2], row=r))
        if limited:
            cells.append(left_limits_text(r))
        out.append(cells)
    return headers, out


class _NoAliases(yaml.SafeDumper):
    """YAML without anchors and aliases (``*id001``): each value written where it applies."""

    def ignore_aliases(self, data) -> bool:
        return True


def appendix(pages: _Pages) -> None:
    """The appendix: the per-run figures, every run's results per panel, the resolved config.

    Parameters
    ----------
    pages : reports.pages._Pages
        The document being written.
    """
    ctx, doc = pages.ctx, pages.doc
    doc.appendix()
    pages.section("Per-run figures", "sec-app-figures", "appendix-figures")
    for j in pages.figs["appendix"]:
        pages.figure(j)
    pages.section("Results per case", "sec-app-tables", "appendix-tables")
    doc.para(
        "Every run of each case (errors in mm, times in s). The full tables, all columns, "
        "are tables/tracking.csv and tables/effort.csv beside this report." + _left_words(ctx)
    )
    by_panel: dict[str, list] = {}
    for r in ctx.rows:
        by_panel.setdefault(_panel_key(r, ctx.roles), []).append(r)
    for pname, prows in by_panel.items():
        h, rows = panel_results_table(ctx, pname, prows)
        pages.table(
            h,
            rows,
            f"Results, {_title(pname)}.",
            f"tab-results-{_slug(pname)}",
            size="7pt",
            widths={"controller": "1.3fr", LEFT_LIMITS: "1.5fr"},
        )
    pages.section("Resolved configuration", "sec-app-config", "config")
    doc.raw_block(
        yaml.dump(
            ctx.config, Dumper=_NoAliases, sort_keys=False, default_flow_style=None, width=100
        )
        if ctx.config
        else "(no config.resolved.yaml in the results folder)"
    )
