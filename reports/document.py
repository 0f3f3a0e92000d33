"""The typeset report: a small builder of Typst source, compiled to PDF by the ``typst``
package (it bundles the Typst compiler and its fonts; no TeX install), and atomic file writes.

Every piece of user text (labels, names, descriptions, table cells) enters the Typst source as
a *string literal* (:func:`lit`, :func:`text`), never as markup, so a label such as
``$\\alpha$ #x *y*`` or ``]{`` prints as written and cannot break the build. Figures are SVG
files next to the source; numbered captions and cross-references are Typst's own
(``@fig-name`` reads "Figure 3"); headings give the PDF outline.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from study.core.resultsio import atomic_write as _atomic_write

from .tableshape import check_rows, column_widths

__all__ = ["lit", "text", "Document", "atomic_write", "compile_pdf", "label_id"]


def atomic_write(path: Path | str, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically, its folder made first: a reader (or a kill -9
    half-way) sees the old file or the new one, never a truncated one
    (:func:`study.core.resultsio.atomic_write`, the one implementation)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return _atomic_write(path, data)


def lit(s: object) -> str:
    """A Typst string literal holding ``s`` exactly (backslash, quote, newlines escaped)."""
    s = str(s)
    s = s.replace("\\", "\\\\").replace('"', '\\"')
    s = s.replace("\r", " ").replace("\n", " ").replace("\t", " ")
    return f'"{s}"'


def text(s: object) -> str:
    """``s`` as literal text inside Typst markup (``#{"..."}``: no markup is interpreted)."""
    return "#{" + lit(s) + "}"


def label_id(name: str) -> str:
    """A Typst label from a figure/table name (letters, digits, '-', '_')."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "x"


@dataclass
class Document:
    """Typst source, built in reading order.

    Attributes
    ----------
    title, subtitle : str
    meta : list of str
        Lines under the title (date, commit ...), as plain text.
    parts : list of str
        Typst source of the body, appended by the methods below.
    """

    title: str
    subtitle: str = ""
    meta: list[str] = field(default_factory=list)
    parts: list[str] = field(default_factory=list)

    def heading(self, s: str, level: int = 1, label: str | None = None) -> None:
        lab = f" <{label_id(label)}>" if label else ""
        self.parts.append(f"#heading(level: {level}, {lit(s)}){lab}\n")

    def appendix(self) -> None:
        """Headings from here on are numbered A, B, ... (and A.1 ...)."""
        self.parts.append(
            '#pagebreak()\n#counter(heading).update(0)\n#set heading(numbering: "A.1")\n'
        )

    def para(self, *pieces: str, raw: Sequence[bool] | None = None) -> None:
        """A paragraph of literal text pieces; ``raw[i]`` True passes piece i as markup (for
        cross-references made by :meth:`ref`)."""
        raw = raw or [False] * len(pieces)
        self.parts.append(
            "".join(p if r else text(p) for p, r in zip(pieces, raw, strict=True)) + "\n\n"
        )

    @staticmethod
    def ref(name: str) -> str:
        """A cross-reference to a figure or table (markup: pass with ``raw=True``)."""
        return f"@{label_id(name)}"

    def bullets(self, items: Sequence[str]) -> None:
        self.parts.append("".join(f"- {text(i)}\n" for i in items) + "\n")

    def figure(self, path: str, caption: str, name: str, width: str = "100%") -> None:
        self.parts.append(
            f"#figure(image({lit(path)}, width: {width}), caption: [{text(caption)}])"
            f" <{label_id(name)}>\n\n"
        )

    def table(
        self,
        headers: Sequence[str],
        rows: Sequence[Sequence[str]],
        caption: str,
        name: str,
        widths: Mapping[str, str] | Sequence[str] | None = None,
        align: Sequence[str] | None = None,
        size: str = "8pt",
        notes: Sequence[str] = (),
    ) -> None:
        """A numbered table (caption above), header row bold, thin rules (booktabs style); a
        table longer than the rest of its page goes on over the next, its header repeated.

        ``widths`` is best a mapping header -> width (:func:`reports.tableshape.column_widths`:
        the widths follow the header); every row must have the header's column count
        (:class:`reports.tableshape.TableShapeError` otherwise).
        """
        n = len(headers)
        check_rows(headers, rows, name)
        widths = column_widths(headers, widths, name)
        cols = "(" + ", ".join(widths) + ")" if widths else str(n)
        al = "(" + ", ".join(align) + ")" if align else "left"
        head = ", ".join(f"[*{text(h)}*]" for h in headers)
        body = "".join(", " + ", ".join(lit("" if c is None else c) for c in r) for r in rows)
        note = "".join(f"#block(width: 100%, text(size: 7pt, {lit(x)}))\n" for x in notes)
        self.parts.append(
            f"#figure(kind: table, caption: [{text(caption)}], {{\n"
            f"  set text(size: {size})\n"
            f"  set par(justify: false)\n"  # narrow cells: ragged, not stretched word gaps
            f"  table(columns: {cols}, align: {al}, stroke: none, inset: (x: 3pt, y: 2pt),\n"
            f"    table.header(table.hline(stroke: 0.6pt), {head}, table.hline(stroke: 0.4pt))"
            f"{body},\n"
            f"    table.hline(stroke: 0.6pt))\n"
            f"}}) <{label_id(name)}>\n{note}\n"
        )

    def raw_block(self, s: str, size: str = "7pt") -> None:
        """Monospaced text (e.g. the resolved config), exactly as given, at ``size`` itself
        (Typst sets raw text at 0.8 em: a show rule sizes it absolutely) and at least
        :data:`MIN_TEXT_PT`; a line too long for the page wraps (Typst breaks it at a space)."""
        if _pt(size) < MIN_TEXT_PT:
            raise ValueError(f"raw_block: {size} is below the report's {MIN_TEXT_PT:g} pt minimum")
        self.parts.append(
            f"#block({{ show raw: set text(size: {size}); raw({lit_block(s)}, block: true) }})\n\n"
        )

    def outline(self) -> None:
        """The table of contents here, on a page of its own start (else after the title)."""
        self.parts.append("#pagebreak(weak: true)\n#outline(depth: 2)\n\n")

    def pagebreak(self) -> None:
        self.parts.append("#pagebreak()\n")

    def source(self) -> str:
        meta = "".join(f"#text(size: 9pt, {lit(m)})\\\n" for m in self.meta)
        sub = f"#text(size: 11pt, {lit(self.subtitle)})\n\n" if self.subtitle else ""
        head = (
            f"#set document(title: {lit(self.title)})\n"
            '#set page(paper: "a4", margin: (x: 2cm, y: 2cm), numbering: "1")\n'
            "#set text(size: 10pt)\n#set par(justify: true)\n"
            '#set heading(numbering: "1.1")\n'
            "#show figure.where(kind: table): set figure.caption(position: top)\n"
            "#show figure: set block(breakable: false)\n"
            # a long table goes on over the page, its header repeated, rather than leaving
            # the rest of the page blank
            "#show figure.where(kind: table): set block(breakable: true)\n"
            f"{KEEP_WITH_NEXT}\n"
            f'#align(center)[#text(size: 17pt, weight: "bold", {lit(self.title)})\n\n{sub}{meta}]\n'
        )
        if not any(p.startswith("#pagebreak(weak: true)\n#outline(") for p in self.parts):
            head += "#outline(depth: 2)\n\n"
        return head + "".join(self.parts)


#: No heading alone at a page foot: a heading takes the page only with room under it for
#: :data:`HEADING_ROOM` of what follows (else it starts the next page), and sticks to the
#: block after it (a figure, a table).
HEADING_ROOM = "6em"
KEEP_WITH_NEXT = (
    f"#show heading: it => block(breakable: false, sticky: true, {{ it; v({HEADING_ROOM}) }})"
    f" + v(-{HEADING_ROOM})"
)

#: The smallest text a report prints, pt (tables, notes, the config appendix).
MIN_TEXT_PT = 7.0


def _pt(size: str) -> float:
    """A Typst length in pt (``"7pt"``, ``"7.5pt"``) as a number."""
    m = re.fullmatch(r"\s*([0-9.]+)\s*pt\s*", str(size))
    if not m:
        raise ValueError(f"text size {size!r}: give it in pt (e.g. '7pt')")
    return float(m.group(1))


def lit_block(s: str) -> str:
    """A string literal that keeps newlines (for raw blocks)."""
    s = s.replace("\\", "\\\\").replace('"', '\\"').replace("\t", "    ")
    return '"' + s.replace("\r", "").replace("\n", "\\n") + '"'


def compile_pdf(source: str, root: Path, out: Path) -> Path:
    """Compile Typst ``source`` (paths relative to ``root``) and write ``out`` atomically.

    The source is kept beside it as ``report.typ`` (also written atomically).

    Raises
    ------
    RuntimeError
        With the compiler's message when the source does not compile.
    """
    import typst

    src = atomic_write(root / (out.stem + ".typ"), source)
    try:
        pdf = typst.compile(str(src), root=str(root))
    except Exception as exc:  # the compiler's error type is not part of its API
        raise RuntimeError(f"{src}: typst could not compile the report: {exc}") from exc
    return atomic_write(out, pdf)
