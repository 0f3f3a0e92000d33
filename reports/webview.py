"""The report's web view, ``index.md``: the same sections, tables and figures as report.pdf, in
Markdown.
"""

from __future__ import annotations

from study.core.text import markdown as md

from .answer import case_verdict_table
from .pages import _Context, _meta_lines, paper_rows
from .setup import case_table, controller_table, sweep_lines, verdict_table
from .studyfacts import (
    is_paper_study,
)
from .tableshape import check_rows


def _md_table(headers, rows) -> str:
    check_rows(headers, rows, "index.md table")
    # every cell is text (the user's labels among it): literal Markdown, on one line
    out = ["| " + " | ".join(md(h, cell=True) for h in headers) + " |"]
    out += ["|" + "---|" * len(headers)]
    out += ["| " + " | ".join(md(c, cell=True) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _index(ctx: _Context, gifs) -> str:
    """The web view: the same sections, tables and figures as report.pdf.

    Every text it shows is plain text (as report.pdf prints it: the user's names, labels and
    descriptions among it), written as literal Markdown (:func:`study.core.text.markdown`);
    the only markup is this function's own."""
    out = [f"# Study {md(ctx.name)}", "", md(ctx.config.get("description") or ""), ""]
    out += [f"*{md(m)}*  " for m in _meta_lines(ctx)] + ["", "[report.pdf](report.pdf)", ""]
    n = 0

    def figures(sec: str) -> list[str]:
        nonlocal n
        lines = []
        for j in ctx.figs:
            if j.section != sec or j.number in ctx.failed:
                continue
            n += 1
            also = ", ".join(
                f"[{fmt.upper()}](figures/{j.name}.{fmt})" for fmt in ctx.formats if fmt != "svg"
            )
            if j.lead:
                lines += [f"Figure {n} shows {md(j.lead_what)}:", ""]
                lines += [f"- {md(x)}" for x in j.lead] + [""]
            lines += [
                f"![Figure {n}](figures/{j.name}.svg)",
                "",
                f"**Figure {n}.** {md(j.caption)}" + (f" ({also})" if also else ""),
                "",
            ]
        return lines

    out += ["## Verdict", ""]  # page 1: the answer, its figure, the verdict per case
    if ctx.claims:
        out += [x for a in ctx.answer for x in (md(a), "")]
        out += figures("answer")
        h, rows = case_verdict_table(ctx.claims, ctx.facts)
        out += [_md_table(h, rows) if rows else _md_table(*verdict_table(ctx.claims))]
        if rows:
            out += ["### Verdict per comparison", "", _md_table(*verdict_table(ctx.claims))]
    else:
        out += [f"- {md(s)}" for s in ctx.sentences[:8]] + [""]
        out += figures("answer")
    out += [f"- {md(note)}" for note in ctx.notes]
    out += [
        "## Setup",
        "",
        _md_table(*case_table(ctx.config)),
        _md_table(*controller_table(ctx.config)),
    ]
    out += [f"- {md(s)}" for s in sweep_lines(ctx.config)] + [""]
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
            out += [md(ctx.glance_note), ""]
        out += figures(sec)
    h, rows, notes = paper_rows(ctx)
    if rows:
        out += ["## Beside the paper's printed numbers", "", _md_table(h, rows)]
        out += [f"*{md(x)}*" for x in notes] + [""]
    out += ["## Tables", ""]
    for slug, tab in ctx.tables:
        out.append(
            f"- {md(tab.title)}: [Markdown](tables/{slug}.md), [CSV](tables/{slug}.csv), "
            f"[LaTeX](tables/{slug}.tex)"
        )
    if gifs:
        out += ["", "## Animations", ""] + [f"![{md(p.stem)}]({p.name})" for p in gifs]
    return "\n".join(out) + "\n"
