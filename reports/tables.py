"""Tables from a study's ``summary.csv``: per rig and controller, as Markdown, CSV and LaTeX.

The summary's exact column names belong to the study runner; this module recognises the
metrics it knows by name patterns (:data:`METRIC_KINDS`), so ``max_abs_error_x``,
``max_error_x_m`` and ``err_max[x]`` all read as "max |e| in x". A trailing unit
(``_m``, ``_s``, ``_ms``, ``_us``, ``_N``) is honoured; solve times are shown in ms.
Columns it does not know are either swept parameters (they vary between rows) or ignored.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .paper import PAPER_VALUES, source_label
from .tableshape import check_rows

__all__ = [
    "Column",
    "Table",
    "METRIC_KINDS",
    "read_summary",
    "classify_columns",
    "metric_columns",
    "swept_columns",
    "results_tables",
    "paper_table",
    "row_value",
    "worst",
]

# (kind, pattern on the column name, default unit, header text). First match wins, so the
# specific patterns come before the loose ones.
METRIC_KINDS: tuple[tuple[str, str, str, str], ...] = (
    (
        "solve_median",
        r"(solve|step|ctrl|compute).*(median|p50|med)|(median|p50).*(solve|step)",
        "s",
        "median step",
    ),
    ("solve_p95", r"(solve|step|ctrl|compute).*(p95|95)|p95.*(solve|step)", "s", "p95 step"),
    (
        "envelope_violations",
        r"env(elope)?_?(viol(ations?)?|exits?|breach(es)?)",
        "",
        "env. violations",
    ),
    ("envelope_outside", r"env(elope)?_?outside", "s", "outside env."),
    (
        "time_at_limit",
        r"(time|frac|fraction|share)_?(at|on|in)_?(the_)?limit|limit_?(time|frac)"
        r"|t_?at_?limit|saturat",
        "s",
        "at limit",
    ),
    ("recovery", r"recover(y|ed)?(_?time)?", "s", "recovery"),
    ("settle", r"settle", "s", "settled at"),
    ("rms_error", r"rms", "m", "RMS e"),
    ("max_error", r"(max|peak).*err(or)?|err(or)?.*(max|peak)", "m", "max |e|"),
    ("max_tension", r"(max|peak)_?(tension|force|cable)|(tension|force)_?(max|peak)", "N", "max F"),
    # The run's command chattering, in weights per second (study/runs/chatter.py); the per-DOF
    # chatter_<d> (N/s) and chatter_reversals_<d> stay in summary.csv.
    ("chatter", r"^chatter$", "1/s", "chatter per m g"),
)
_ORDER = [k for k, *_ in METRIC_KINDS]
_DISPLAY_ORDER = (
    "max_error",
    "rms_error",
    "recovery",
    "settle",
    "time_at_limit",
    "envelope_violations",
    "envelope_outside",
    "max_tension",
    "chatter",
    "solve_median",
    "solve_p95",
)
_UNIT_SUFFIX = re.compile(r"(?:_|\[|\()(m|mm|s|ms|us|n|pct|percent|frac)\)?\]?$", re.I)
_SCALE_TO_BASE = {
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "s": ("s", 1.0),
    "ms": ("s", 1e-3),
    "us": ("s", 1e-6),
    "n": ("N", 1.0),
    "pct": ("%", 1.0),
    "percent": ("%", 1.0),
    "frac": ("", 1.0),
}
_ID_KEYS = ("id", "run_id", "run", "name")
_LABEL_KEYS = ("label", "controller_label", "controller", "controller_name")
_RIG_KEYS = ("rig", "rig_name", "plant")
_META_KEYS = {"status", "message", "error", "path", "record", "file", "traceback", "seed_used"}
_IGNORED = re.compile(r"(path|file|record|message|wall|elapsed|hash|created|host|traceback)", re.I)


@dataclass(frozen=True)
class Column:
    """A recognised metric column.

    Attributes
    ----------
    name : str
        The column name in the summary.
    kind : str
        One of :data:`METRIC_KINDS`' kinds.
    component : str
        The DOF name or cable number it is for ("" for whole-run metrics).
    unit : str
        Unit of the values in the summary (after reading its suffix): m, s, N, % or "".
    scale : float
        Factor from the summary's values to ``unit`` (e.g. 1e-3 for a ``_ms`` column).
    """

    name: str
    kind: str
    component: str
    unit: str
    scale: float = 1.0

    @property
    def header(self) -> str:
        head = dict((k, h) for k, _, _, h in METRIC_KINDS)[self.kind]
        if self.component:
            head += f" {self.component}"
        unit = self.display_unit
        return f"{head} ({unit})" if unit else head

    @property
    def display_unit(self) -> str:
        # Step times are microseconds-to-milliseconds quantities: show ms.
        return "ms" if self.kind.startswith("solve") and self.unit == "s" else self.unit

    def display(self, value: float) -> float:
        """The summary's value in :attr:`display_unit`."""
        v = value * self.scale
        return v * 1e3 if self.display_unit == "ms" else v


# ---------------------------------------------------------------------------- reading
def _convert(text: str):
    if text is None:
        return None
    s = text.strip()
    if s == "":
        return None
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        if re.fullmatch(r"[+-]?\d+", s):
            return int(s)
        return float(s)  # also nan, inf
    except ValueError:
        return s


def read_summary(path: str | Path) -> list[dict]:
    """Rows of a ``summary.csv`` as dicts, numbers converted (ints, floats, nan, inf), empty
    cells as ``None``, other text kept.

    Raises
    ------
    ReportError
        One line naming the file, when it is missing, binary, not UTF-8, not CSV, or has rows
        that do not match its header (truncated or edited by hand).
    """
    from study.core.resultsio import ResultsError, read_summary_table

    from .errors import ReportError

    try:
        columns, rows = read_summary_table(path, required=())
    except ResultsError as exc:
        raise ReportError(str(exc)) from None
    return [{k: _convert(v) for k, v in zip(columns, row, strict=True)} for row in rows]


def _first_key(names: Iterable[str], keys: Sequence[str]) -> str | None:
    low = {n.lower(): n for n in names}
    return next((low[k] for k in keys if k in low), None)


def _parse_metric(name: str, dof_hint: Sequence[str]) -> Column | None:
    base, suffix = name, None
    unit_m = _UNIT_SUFFIX.search(name)
    if unit_m:
        base, suffix = name[: unit_m.start()], unit_m.group(1).lower()
    for kind, pat, unit, _ in METRIC_KINDS:
        m = re.search(pat, base, re.I)
        if not m:
            continue
        u, scale = unit, 1.0
        if kind == "time_at_limit" and re.search(r"frac|share|fraction", name, re.I):
            u = "%" if suffix in ("pct", "percent") else ""
        elif suffix is not None and kind != "envelope_violations":
            su, sscale = _SCALE_TO_BASE[suffix]
            if su == unit:
                u, scale = su, sscale
            else:  # not a unit of this metric ("_m" on a tension): part of the name
                base = name
        comp = _component(base[m.end() :], base, kind, dof_hint)
        return Column(name, kind, comp, u, scale)
    return None


def _component(rest: str, base: str, kind: str, dof_hint: Sequence[str]) -> str:
    # The DOF or cable a metric is for: what follows the matched words ("_x", "[2]", "_c1"),
    # else a trailing token of the name that is a DOF name or a number.
    tokens = [t for t in re.split(r"[_\[\]().\s-]+", rest) if t]
    if not tokens:
        tail = re.split(r"[_\[\]().\s-]+", base.strip("_[]() "))
        tokens = [tail[-1]] if tail and (tail[-1] in dof_hint or tail[-1].isdigit()) else []
    if not tokens:
        return ""
    tok = tokens[-1]
    if kind == "max_tension":
        digits = re.sub(r"^(cable|c|f)", "", tok, flags=re.I)
        return digits if digits.isdigit() else tok
    if tok.lower() in (
        "abs",
        "error",
        "err",
        "max",
        "time",
        "s",
        "t",
        "fraction",
        "frac",
        "share",
        "at",
        "limit",
        "count",
        "n",
    ):
        return ""
    return tok


def classify_columns(rows: Sequence[Mapping]) -> dict:
    """Sort a summary's columns into roles.

    Returns
    -------
    dict
        ``id``, ``label``, ``rig``, ``status`` (column names or None), ``metrics`` (list of
        :class:`Column`, in display order), ``params`` (swept parameter names).
    """
    names = list(rows[0].keys()) if rows else []
    roles = {
        "id": _first_key(names, _ID_KEYS),
        "label": _first_key(names, _LABEL_KEYS),
        "rig": _first_key(names, _RIG_KEYS),
        "status": _first_key(names, ("status",)),
    }
    taken = {v for v in roles.values() if v}
    # The controller's registry name beside its label is a description, not a metric or sweep.
    taken |= {n for n in names if n.lower() in ("controller", "controller_name")}
    dof_hint = ("x", "y", "z", "roll", "pitch", "yaw")
    metrics = []
    for n in names:
        if n in taken or n.lower() in _META_KEYS:
            continue
        col = _parse_metric(n, dof_hint)
        if col is not None and any(_num(r.get(n)) is not None for r in rows):
            metrics.append(col)
    metrics.sort(key=lambda c: (_DISPLAY_ORDER.index(c.kind), _comp_key(c.component)))
    params = _params(rows, names, taken | {c.name for c in metrics})
    return {**roles, "metrics": metrics, "params": params}


def _params(rows, names: list[str], used: set[str]) -> list[str]:
    # The study runner writes the swept keys between "message" and "wall_time"; "case" and
    # "seed" are base columns that matter when they vary. Without that layout: unknown columns
    # that vary and hold short values.
    lower = [n.lower() for n in names]
    extra = [n for n in names if n.lower() in ("case", "seed") and _varies(rows, n)]
    if "message" in lower and "wall_time" in lower:
        i, j = lower.index("message"), lower.index("wall_time")
        return extra + [n for n in names[i + 1 : j] if n not in used]
    return [
        n
        for n in names
        if n not in used
        and n.lower() not in _META_KEYS
        and not _IGNORED.search(n)
        and _varies(rows, n)
    ]


def _comp_key(comp: str):
    order = {"x": 0, "y": 1, "z": 2}
    return (0, int(comp), "") if comp.isdigit() else (1, order.get(comp, 9), comp)


def _varies(rows, name) -> bool:
    vals = {repr(r.get(name)) for r in rows}
    if len(vals) < 2:
        return False
    return all(len(str(r.get(name))) <= 40 for r in rows)


def _num(v) -> float | None:
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, int | float):
        return float(v)
    return None


def metric_columns(rows: Sequence[Mapping], kind: str) -> list[Column]:
    """The recognised columns of one metric kind (e.g. ``"max_error"``), in display order."""
    return [c for c in classify_columns(rows)["metrics"] if c.kind == kind]


def swept_columns(rows: Sequence[Mapping]) -> list[str]:
    """Names of the columns that look like swept parameters (unknown, varying, short)."""
    return classify_columns(rows)["params"]


def row_value(row: Mapping, col: Column) -> float:
    """A row's value of a metric column in the column's base unit (NaN if missing)."""
    v = _num(row.get(col.name))
    return math.nan if v is None else v * col.scale


def worst(row: Mapping, cols: Sequence[Column]) -> float:
    """The largest finite value of a row over several columns (e.g. max error over DOF), in
    their base unit; NaN when none is finite."""
    vals = [row_value(row, c) for c in cols]
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals) if vals else math.nan


# ---------------------------------------------------------------------------- the table
@dataclass
class Table:
    """A small table with one header row.

    Attributes
    ----------
    title : str
    headers : list of str
        Column headers with units.
    rows : list of list
        Cells: str, int, float (NaN shows as an en dash) or None.
    notes : list of str
        Printed under the table (e.g. where the paper's numbers come from).
    """

    title: str
    headers: list[str]
    rows: list[list] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    digits: int = 4

    def cell(self, v) -> str:
        """A cell as text: numbers to :attr:`digits` significant digits."""
        if v is None:
            return "–"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "–"
            if math.isinf(v):
                return "∞" if v > 0 else "-∞"
            if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
                return f"{v:.{self.digits - 1}e}"
            return f"{v:.{self.digits}g}"
        return str(v)

    def check(self) -> None:
        """Raise :class:`reports.tableshape.TableShapeError` unless every row has the
        header's column count (each renderer checks first)."""
        check_rows(self.headers, self.rows, self.title)

    def to_markdown(self) -> str:
        """GitHub-flavoured Markdown, with the title as a heading and the notes below."""
        self.check()
        esc = lambda s: s.replace("|", r"\|")  # noqa: E731
        lines = [
            f"### {self.title}",
            "",
            "| " + " | ".join(map(esc, self.headers)) + " |",
            "|" + "|".join("---" for _ in self.headers) + "|",
        ]
        lines += ["| " + " | ".join(esc(self.cell(v)) for v in r) + " |" for r in self.rows]
        if self.notes:
            lines += [""] + [f"*{n}*" for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_csv(self) -> str:
        """CSV with full-precision numbers (empty cell for missing), headers with units."""
        self.check()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.headers)
        for r in self.rows:
            w.writerow(
                [
                    ""
                    if v is None or (isinstance(v, float) and math.isnan(v))
                    else (repr(v) if isinstance(v, float) else v)
                    for v in r
                ]
            )
        return buf.getvalue()

    def to_latex(self, label: str | None = None) -> str:
        """A LaTeX ``table`` with booktabs rules (``\\usepackage{booktabs}``)."""
        self.check()
        align = "".join("r" if self._numeric(j) else "l" for j in range(len(self.headers)))
        out = [r"\begin{table}[t]", r"\centering", rf"\caption{{{_tex(self.title)}}}"]
        if label:
            out.append(rf"\label{{{label}}}")
        out += [
            r"\small",
            rf"\begin{{tabular}}{{{align}}}",
            r"\toprule",
            " & ".join(_tex(h) for h in self.headers) + r" \\",
            r"\midrule",
        ]
        out += [" & ".join(_tex(self.cell(v)) for v in r) + r" \\" for r in self.rows]
        out += [r"\bottomrule", r"\end{tabular}"]
        for n in self.notes:
            out.append(rf"\par\smallskip{{\footnotesize {_tex(n)}}}")
        out.append(r"\end{table}")
        return "\n".join(out) + "\n"

    def _numeric(self, j: int) -> bool:
        vals = [r[j] for r in self.rows if r[j] is not None]
        return bool(vals) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in vals
        )


_TEX = {
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "\\": r"\textbackslash{}",
    "–": "--",
    "∞": r"$\infty$",
    "|": r"$|$",
}


def _tex(s: str) -> str:
    s = "".join(_TEX.get(ch, ch) for ch in str(s))
    return s.replace(r"-$\infty$", r"$-\infty$")


# ---------------------------------------------------------------------------- study tables
def _sort_key(roles, row):
    vals = [
        str(row.get(roles["rig"], "")) if roles["rig"] else "",
        str(row.get(roles["label"], "")) if roles["label"] else "",
    ]
    vals += [_sortable(row.get(p)) for p in roles["params"]]
    return vals


def _sortable(v):
    return (0, float(v), "") if _num(v) is not None else (1, 0.0, str(v))


def results_tables(rows: Sequence[Mapping], untimed: Collection[str] = ()) -> list[Table]:
    """The per-rig, per-controller results: one row per run, sorted by rig, controller and
    swept parameters. Split in two so each fits a page: tracking (max and RMS error per DOF,
    recovery, time at the limit, envelope violations) and effort (max tension per cable, the
    command's chattering in weights per second, median and p95 step time).

    Values are the summary's own numbers (in the header's unit; step times in ms).

    Parameters
    ----------
    untimed : collection of str
        Run ids whose steps were not timed one by one (the compiled law: each step holds an
        equal share of the kernel's wall time): their p95 step reads
        :data:`UNTIMED_CELL`, their median is that mean per step (said in a note).
    """
    if not rows:
        return []
    roles = classify_columns(rows)
    groups = {
        "Tracking per rig and controller": (
            "max_error",
            "rms_error",
            "recovery",
            "time_at_limit",
            "envelope_violations",
            "envelope_outside",
        ),
        "Cable tensions, command chattering and controller step time per rig and controller": (
            "max_tension",
            "chatter",
            "solve_median",
            "solve_p95",
        ),
    }
    ordered = sorted(rows, key=lambda r: _sort_key(roles, r))
    tables = []
    for title, kinds in groups.items():
        cols = [c for c in roles["metrics"] if c.kind in kinds]
        if not cols:
            continue
        headers = ["rig", "controller", *roles["params"], "status", *[c.header for c in cols]]
        table = Table(title, headers)
        for r in ordered:
            cells = [
                r.get(roles["rig"]) if roles["rig"] else None,
                r.get(roles["label"]) if roles["label"] else None,
                *[r.get(p) for p in roles["params"]],
                r.get(roles["status"]) if roles["status"] else None,
            ]
            shared = roles["id"] is not None and str(r.get(roles["id"])) in untimed
            for c in cols:
                v = _num(r.get(c.name))
                if shared and c.kind in UNTIMED_KINDS:
                    cells.append(UNTIMED_CELL)
                    continue
                cells.append(math.nan if v is None else c.display(v))
            table.rows.append(cells)
        if untimed and any(c.kind in UNTIMED_KINDS for c in cols):
            table.notes.append(
                f"{UNTIMED_CELL}: a run of the compiled law is not timed step by step; each "
                "control step holds an equal share of the kernel's wall time, so its median "
                "step is that mean per step."
            )
        tables.append(table)
    return tables


#: The step-time columns that a run without per-step timings cannot fill (its median is the
#: mean per step; the summary's solve_max is not tabled).
UNTIMED_KINDS = ("solve_p95",)
#: What those cells say for such a run.
UNTIMED_CELL = "n/a (not timed per step)"


def paper_table(rows: Sequence[Mapping], controller: str | None = "envelope") -> Table:
    """Our numbers beside the paper's printed ones: paper, ours, difference, or why not.

    One line per (printed value, case of ours it compares with). A printed simulation value
    is set beside the runs whose case label names its paper case (``nolimit`` for "no limit",
    ``limit2`` for "Limit 2"); an experimental value is never set beside a simulation. Where
    no run of ours is comparable the line says why. Printed values for rigs not in the study
    are left out.

    Parameters
    ----------
    controller : str or None
        Our runs to compare: those whose registry name (``controller`` column) or label starts
        with this (the paper's numbers are its envelope controller's); None for every run. Per
        case, the first such run speaks.
    """
    roles = (
        classify_columns(rows)
        if rows
        else {"metrics": [], "rig": None, "label": None, "id": None, "params": []}
    )
    rigs = {str(r.get(roles["rig"])) for r in rows} if roles["rig"] else set()
    table = Table(
        "Our results beside the paper's printed numbers",
        ["rig", "quantity", "paper case", "source", "paper", "ours", "ours - paper", "our run"],
    )

    def ours_ok(r) -> bool:
        if controller is None:
            return True
        name = str(r.get("controller") or "")
        return name.startswith(controller) or str(r.get(roles["label"], "")).startswith(controller)

    for pv in PAPER_VALUES:
        if pv.rig not in rigs:
            continue
        unit = "m" if pv.kind == "max_error" else "N"
        what = (
            f"max |e| {pv.component} ({unit})"
            if pv.kind == "max_error"
            else f"max F{pv.component} ({unit})"
        )
        cols = [c for c in roles["metrics"] if c.kind == pv.kind and c.component == pv.component]
        if not cols and pv.rig == "one_cable" and pv.kind == "max_error":
            cols = [c for c in roles["metrics"] if c.kind == "max_error" and not c.component]
        base = [pv.rig, what, pv.case, source_label(pv.source), pv.value]
        cand = [r for r in rows if str(r.get(roles["rig"])) == pv.rig and ours_ok(r)]
        if not cols:
            table.rows.append([*base, None, None, "not comparable: the summary has no such column"])
            continue
        if not cand:
            table.rows.append([*base, None, None, "no run of this rig"])
            continue
        if pv.source == "exp":
            # An experiment's number includes its sensor, winches and cables; an ideal
            # simulation of another trajectory is no measure of it (the robustness study is).
            table.rows.append([*base, None, None, "not comparable: the paper's experiment"])
            continue
        # A printed simulation number belongs to one scenario of the paper's Section IV-A: only
        # a run whose case names it (e.g. "one_limit2" for "Limit 2") is set beside it. Pairing
        # by "a limit binds" alone would set other references and rigs' lifts beside it.
        key = re.sub(r"[^a-z0-9]", "", pv.case.lower())
        named = [r for r in cand if key and key in re.sub(r"[^a-z0-9]", "", _case_of(r).lower())]
        per_case: dict[str, Mapping] = {}
        for r in named:
            per_case.setdefault(_case_of(r), r)
        if not per_case:
            table.rows.append(
                [
                    *base,
                    None,
                    None,
                    f"not comparable: no case of this study is the paper's "
                    f"'{pv.case}' scenario (a case label naming it, e.g. in "
                    "configs/section4a/paper_numbers.yaml)",
                ]  # fmt: skip
            )
            continue
        for r in per_case.values():
            v = row_value(r, cols[0])
            table.rows.append([*base, v, v - pv.value, _run_name(r, roles)])
    table.notes.append(
        "Paper values: the paper's envelope controller (Sec. IV-A); 'paper (exp)' is its "
        "experiment, 'paper (sim)' its simulation, 'paper' where it does not say. A printed "
        "simulation number is set beside our runs of the same Section IV-A scenario only (a "
        "case label naming it); an experiment's is not set beside an ideal simulation (it "
        "includes its sensor, winches and cables: configs/robustness.yaml studies that gap). The "
        "paper's two- and four-cable tensions are the levels printed in its text (Figs. 8, 11)."
    )
    return table


def _case_of(row: Mapping) -> str:
    v = row.get("case")
    return "" if v is None else str(v)


def _run_name(row, roles) -> str:
    parts = [str(row.get(roles["label"])) if roles["label"] else ""]
    if _case_of(row):
        parts.append(_case_of(row))
    parts += [
        f"{p}={row.get(p)}"
        for p in roles["params"]
        if p.lower() != "case" and row.get(p) is not None and len(str(row.get(p))) <= 20
    ]
    if roles["id"] and not roles["params"]:
        parts.append(str(row.get(roles["id"])))
    return ", ".join(p for p in parts if p)
