"""The report's document: its sections in order (verdict, setup, results at a glance,
paper-style figures, the paper's numbers, the appendix) for ``report.pdf``
(:class:`reports.document.Document`), from a :class:`_Context` of everything the report knows.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .answer import _best_words, case_verdict_table
from .appendix import appendix
from .document import Document
from .factors import factor_section
from .jobs import FigJob
from .leaderboard import board_table, leaderboard, metric_words, wins_table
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
    #: Page 1's answer, one sentence per limit kind (:func:`reports.answer.answer_sentences`).
    answer: list[str] = field(default_factory=list)
    #: Case label -> its plain words (:func:`reports.answer.case_facts`).
    facts: dict = field(default_factory=dict)


#: The tallest page 1's figure is printed (in): the verdict table follows it on the page.
PAGE_ONE_HEIGHT = 3.2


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
    lines.append(runs_line(ctx.rows, ctx.roles["status"], ctx.roles.get("label")))
    return lines


def runs_line(rows, status_key: str | None, label_key: str | None) -> str:
    """``runs: 9 diverged, 2 hit_floor, 88 ok (not ok: ENV 10 ms: 9 diverged, 2 hit_floor)``:
    the runs by status, and which controllers the runs that did not end ok were."""

    def counted(items) -> str:
        counts: dict[str, int] = {}
        for s in items:
            counts[s] = counts.get(s, 0) + 1
        return ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))

    statuses = [str(r.get(status_key) or "ok") if status_key else "ok" for r in rows]
    line = "runs: " + counted(statuses)
    bad: dict[str, list[str]] = {}
    for r, s in zip(rows, statuses, strict=True):
        if s != "ok" and label_key:
            bad.setdefault(str(r.get(label_key) or "?"), []).append(s)
    if bad:
        line += " (not ok: " + "; ".join(f"{k}: {counted(v)}" for k, v in bad.items()) + ")"
    return line


def paper_rows(ctx: _Context) -> tuple[list[str], list[list[str]], list[str]]:
    tab = next(t for s, t in ctx.tables if s == "paper")
    ours = tab.headers.index("ours")
    if not any(r[ours] is not None for r in tab.rows):
        # Nothing of ours sits beside a printed number (another study than the paper's
        # scenarios): a table of "not comparable" lines would only be noise; leave it out.
        return tab.headers, [], tab.notes
    return tab.headers, [[tab.cell(v) for v in r] for r in tab.rows], tab.notes


class _Pages:
    """The document being written and its table of contents (``contents.json``), with the
    figures of each section that were drawn."""

    def __init__(self, ctx: _Context):
        self.ctx = ctx
        self.doc = Document(
            title=f"Study {ctx.name}",
            subtitle=str(ctx.config.get("description") or ""),
            meta=_meta_lines(ctx),
        )
        self.contents: list[dict] = []
        self.figs = {
            s: [j for j in ctx.figs if j.section == s and j.number not in ctx.failed]
            for s in ("answer", "glance", "paper", "appendix")
        }

    def section(self, title: str, label: str, name: str, listed: str | None = None) -> None:
        """A heading, and its entry in the contents (``listed``: the entry's title there)."""
        self.doc.heading(title, label=label)
        self.contents.append({"kind": "section", "name": name, "title": listed or title})

    def figure(self, j: FigJob) -> None:
        doc = self.doc
        if j.lead:  # what the figure shows, in numbers, before it
            doc.para(doc.ref(f"fig-{j.name}"), f" shows {j.lead_what}:", raw=[True, False])
            doc.bullets(j.lead)
        cap = 6.7  # the text width
        if j.section == "answer" and j.height:  # page 1 holds the verdict table too
            cap = min(cap, PAGE_ONE_HEIGHT * j.width / j.height)
        width = f"{min(j.width, cap):.2f}in" if j.width else "100%"
        doc.figure(f"figures/{j.name}.svg", j.caption, f"fig-{j.name}", width=width)
        self.contents.append(
            {
                "kind": "figure",
                "name": j.name,
                "title": j.caption,
                "file": f"figures/{j.name}.svg",
                "files": [f"figures/{j.name}.{fmt}" for fmt in self.ctx.formats],
            }
        )

    def table(self, headers, rows, caption, name, **kw) -> None:
        self.doc.table(headers, rows, caption, name, **kw)
        self.contents.append({"kind": "table", "name": name, "title": caption})


def _document(ctx: _Context) -> tuple[Document, list[dict]]:
    """The report's document and its contents, section by section."""
    pages = _Pages(ctx)
    first = _leaderboard if pages.ctx.config.get("leaderboard") else _verdict
    order = (first, _contents, _board_detail, _setup, _glance, _paper, _numbers, appendix,
             _verdict_detail)  # fmt: skip
    for write in order:
        write(pages)
    return pages.doc, pages.contents


#: What the verdict's first paragraph says of how claims are counted.
_VERDICT_RULES = (
    "The claims this study states, evaluated per case and per setting from "
    "summary.csv; margins are signed so that a positive margin favours the claim, "
    "and margins within the claim's margin of practical equivalence count as ties. A "
    "run that failed (diverged, hit the floor, a fault) loses its comparisons; a "
    "comparison is missing when a run it needs is absent; it is not applicable, and "
    "not counted, "
    "when the study gives the controller no run of its own in that case (its run "
    "there is another case's: the case changes nothing it sees). The figures of "
)


def _verdict(pages: _Pages) -> None:
    """1. Page 1: the answer in a sentence per limit kind, its figure, and the verdict per
    case in plain words (the per-comparison detail is in the appendix,
    :func:`_verdict_detail`); without claims, the study in brief."""
    ctx, doc = pages.ctx, pages.doc
    pages.section("Verdict", "sec-verdict", "verdict")
    if not ctx.claims:
        doc.para(
            "This study states no claims (a claims: section in the study file lists "
            "the comparisons the report should evaluate first). In brief:"
        )
        doc.bullets(ctx.sentences[:8])
        if ctx.notes:
            doc.bullets(ctx.notes)
        for j in pages.figs["answer"]:  # the first at-a-glance figure
            pages.figure(j)
        return
    for sentence in ctx.answer:
        doc.para(sentence)
    for j in pages.figs["answer"]:
        pages.figure(j)
    h, rows = case_verdict_table(ctx.claims, ctx.facts)
    if not rows:  # no comparison claim (printed values, trends): their verdict table here
        _verdict_claims(pages, "Verdict of the study's claims.")
        return
    if rows:
        pages.table(
            h,
            rows,
            f"Verdict per case: the subject minus the {_best_words(ctx.claims)} of the case "
            "(which one after 'vs'); a tie is a difference within the claim's margin; a run "
            "that failed loses. Every comparison is in the appendix (Verdict per comparison).",
            "tab-verdict",
            widths=["1.7fr"] + ["1.6fr"] * (len(h) - 1),
            size="7pt",
        )


#: How page 1 words the leaderboard's rules (reports.leaderboard's docstring has them all).
_BOARD_RULES = (
    "Per metric (lower is better) the controllers are ranked in each case: runs within the "
    "margin of practical equivalence of a group's best, max(the metric's resolution, 1 % of "
    "the larger value), share its rank (competition ranking: two tied for first, the next is "
    "third); a finished run with no value where one was due (never back within the band) "
    "ranks after every value, a run that stopped ranks last; a metric that does not apply to a "
    "case (a box metric under a tension limit) is not ranked there. Each cell: the median rank "
    "over the cases the controller ran in, and (wins / cases ranked)."
)


def _boards(ctx: _Context) -> list:
    """The leaderboard of each metric the study's ``leaderboard:`` names."""
    spec = ctx.config["leaderboard"]
    return [leaderboard(ctx.rows, m, spec.get("cases") or ()) for m in spec["metrics"]]


def _leaderboard(pages: _Pages) -> None:
    """1. Page 1 of a benchmark: the leaderboard, how it ranks, how the controllers were
    tuned, and one figure (the first at-a-glance one)."""
    ctx, doc = pages.ctx, pages.doc
    pages.section("Leaderboard", "sec-leaderboard", "leaderboard")
    boards = _boards(ctx)
    doc.para(_BOARD_RULES)
    tuning = str(ctx.config["leaderboard"].get("tuning") or "")
    if tuning:
        doc.para(
            "Tuning: " + tuning + " The tuned values are in ",
            doc.ref("tab-controllers"),
            ".",
            raw=[False, True, False],
        )
    h, rows = board_table(boards)
    pages.table(
        h,
        rows,
        "Leaderboard: median rank over the cases (wins / cases ranked), by the first metric's "
        "median rank; per metric where each wins in the Leaderboard per metric section.",
        "tab-leaderboard",
        widths=["1.2fr"] + ["1fr"] * (len(h) - 1),
        size="7.5pt",
    )
    for j in pages.figs["answer"]:
        pages.figure(j)


def _board_detail(pages: _Pages) -> None:
    """Per metric of the leaderboard: each controller's median rank, its ranks' range and the
    cases it wins; then the rank of every controller in every case."""
    ctx = pages.ctx
    if not ctx.config.get("leaderboard"):
        return
    pages.section("Leaderboard per metric", "sec-board-detail", "board-detail")
    for b in _boards(ctx):
        h, rows = wins_table(b)
        pages.table(
            h, rows, f"Leaderboard of {metric_words(b.metric)}: where each controller wins.",
            f"tab-board-{_name(b.metric)}", widths=["1fr", "0.7fr", "0.6fr", "0.5fr", "4fr"],
            size="7pt",
        )  # fmt: skip
    for b in _boards(ctx):
        h, rows = _case_ranks(b)
        pages.table(
            h, rows,
            f"Rank of each controller in each case, {metric_words(b.metric)} (- : not run).",
            f"tab-ranks-{_name(b.metric)}", widths=["2.2fr"] + ["1fr"] * (len(h) - 1),
            size="6pt",
        )  # fmt: skip


def _name(metric: str) -> str:
    return metric.replace("_", "-")


def _case_ranks(board) -> tuple[list[str], list[list[str]]]:
    """Cases as rows, the controllers (by median rank) as columns, the rank in each cell."""
    labels = board.order()
    rows = [[c, *[str(rk.get(k, "-")) for k in labels]] for c, rk in board.ranks.items()]
    return ["case", *labels], rows


def _contents(pages: _Pages) -> None:
    """The table of contents after page 1 (the answer comes first)."""
    pages.doc.outline()


def _verdict_detail(pages: _Pages) -> None:
    """The verdict per comparison (every MPC family and setting), in the appendix, when
    page 1 gave the verdict per case."""
    ctx = pages.ctx
    if not ctx.claims or not case_verdict_table(ctx.claims, ctx.facts)[1]:
        return
    pages.section("Verdict per comparison", "sec-verdict-detail", "verdict-detail")
    _verdict_claims(pages, "Verdict of the study's claims, every comparison.")


def _verdict_claims(pages: _Pages, caption: str) -> None:
    """The verdict table of every claim (count, where it holds and fails, margins)."""
    ctx, doc = pages.ctx, pages.doc
    h, rows = verdict_table(ctx.claims)
    doc.para(
        _VERDICT_RULES,
        doc.ref("sec-glance"),
        " show the numbers behind it.",
        raw=[False, True, False],
    )
    pages.table(
        h,
        rows,
        caption,
        "tab-verdict-detail",
        widths=["1.3fr", "0.7fr", "2fr", "2fr", "1.1fr"],
        size="7.5pt",
    )
    if ctx.notes:
        doc.bullets(ctx.notes)


def _setup(pages: _Pages) -> None:
    """2. The setup: the cases, the controllers and what is swept on top of the cases."""
    cfg, doc = pages.ctx.config, pages.doc
    pages.section("Setup", "sec-setup", "setup")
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
    pages.table(
        h,
        rows,
        "Cases (the long values are named by the case label from here on).",
        "tab-cases",
        widths=CASE_WIDTHS,
        size="7pt",
    )
    h, rows = controller_table(cfg)
    pages.table(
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
    # The factor table (issue 24 item 2): after the verdict, once the cases are defined.
    factor_section(pages)


def _glance(pages: _Pages) -> None:
    """3. The results at a glance: the summary figures."""
    ctx, figs = pages.ctx, pages.figs["glance"]
    pages.section("Results at a glance", "sec-glance", "glance")
    if figs:
        pages.doc.para(
            # the dot charts lead even where their first moved to page 1 (said next)
            _glance_lead({j.kind for j in figs} | ({"glance"} if _moved(pages) else set()))
            + (" The first of them is on page 1." if _moved(pages) else "")
            + (f" {ctx.glance_note}" if ctx.glance_note else "")
        )
    elif _moved(pages):
        pages.doc.para(
            "The at-a-glance figure, each controller's worst error and the time after which "
            "it stays back within the band, is on page 1 (",
            pages.doc.ref(f"fig-{pages.figs['answer'][0].name}"),
            ").",
            raw=[False, True, False],
        )
    for j in figs:
        pages.figure(j)


#: What each kind of at-a-glance figure shows, in the order the section draws them.
_GLANCE_WORDS = (
    ("robustness", "each metric against each effect's level, one line per controller"),
    ("heatmap", "the main metric over the whole grid of the sweep, a heat map"),
    ("trend", "the trend claims, the metric along each claim's cases"),
    ("headroom", "who wins over the box headroom, a map per metric"),
    ("glance", ""),  # its own words: per case or per grid point (below)
    ("sweep", "each swept setting against the reference"),
)


def _glance_lead(kinds: set[str]) -> str:
    """The section's opening sentence: the figures it holds, in their order, and only those
    (a study of cases x controllers has no effect-level or sweep figure to announce)."""
    per = "grid point shown" if "heatmap" in kinds else "case"
    dots = (
        f"one figure per {per}: each controller's worst error and the time after which it "
        "stays back within the band, with the differences to the reference controller "
        "printed beside each dot"
    )
    parts = [dots if k == "glance" else w for k, w in _GLANCE_WORDS if k in kinds]
    if not parts:
        return ""
    text = parts[0] if len(parts) == 1 else "First " + "; then ".join(parts)
    return text[0].upper() + text[1:] + "."


def _moved(pages: _Pages) -> bool:
    """Page 1 holds an at-a-glance figure (no answer figure: :func:`reports.report.
    _page_one_figure`)."""
    return any(j.kind == "glance" for j in pages.figs["answer"])


def _paper(pages: _Pages) -> None:
    """The paper-style figures (trajectories and tensions, outside the paper's study)."""
    paper = is_paper_study(pages.ctx.config)
    title = "Paper-style figures" if paper else "Trajectories and tensions"
    pages.section(title, "sec-paper", "paper")
    pages.doc.para(
        ("The analogues of the paper's Figs. 13-15: per" if paper else "Per")
        + " case the trajectories and errors of the reference controller and the first "
        "others, and their cable tensions."
    )
    for j in pages.figs["paper"]:
        pages.figure(j)


def _numbers(pages: _Pages) -> None:
    """4. Our results beside the paper's printed numbers, when any sit beside them."""
    h, rows, notes = paper_rows(pages.ctx)
    if not rows:
        return
    pages.section(
        "Beside the paper's printed numbers", "sec-numbers", "numbers",
        listed="Beside the paper's numbers",
    )  # fmt: skip
    pages.table(
        h,
        rows,
        "Our results beside the paper's printed numbers.",
        "tab-paper",
        size="7pt",
        notes=notes,
    )
