"""User text: one check at load, one escape per sink.

A study's free text (its name and description, controller and case labels, claim names and
text, DOF names, every key and string of the document) is checked once, when the study is
loaded (:func:`text_problems`, called by :func:`study.schemas.study.load_study` and
:func:`study.schemas.scenario.load_scenario`): a control character is refused there, with the
key that holds it. Everything else is printable text that may still mean something to a
sink, so each sink escapes it where it writes:

- CSV (``summary.csv``, the report's tables): :func:`csv_cell` (a cell that a spreadsheet
  would read as a formula is prefixed with ``'``), read back by :func:`csv_uncell`
  (:func:`study.core.resultsio.read_summary_table`): the round trip gives the original text;
- Markdown / HTML (``index.md``): :func:`markdown`;
- matplotlib (the figures): :func:`mathtext_literal` (a ``$`` is a dollar sign, not mathtext;
  :func:`reports.style.literal_text` applies it to the user's text of every figure);
- the terminal: :func:`terminal` (no raw escape sequence is ever printed);
- typst: :func:`reports.document.lit` (user text is always a typst string literal).

Stdlib only: the results readers and the command line import it before anything heavy.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterator
from typing import Any

__all__ = [
    "PROSE_KEYS",
    "char_problem",
    "text_problems",
    "csv_cell",
    "csv_uncell",
    "markdown",
    "mathtext_literal",
    "terminal",
]

#: Keys whose text is prose: a YAML block scalar (``description: |``) gives it line breaks
#: and tabs, which are allowed there (and only there); sinks that want one line fold them.
PROSE_KEYS = frozenset({"description", "text"})

#: Characters refused in any text: C0 controls, DEL, C1 controls, the Unicode line and
#: paragraph separators (a line break to some readers, not to others), and the bidirectional
#: embeddings, overrides and isolates (they make text read otherwise than it is stored).
_REFUSED = re.compile(
    "[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff]|(?P<layout>[\t\n])"
)

#: Names of the characters a message names (``unicodedata`` has none for the controls).
_C0_NAMES = {
    0x00: "NUL",
    0x07: "BEL",
    0x08: "backspace",
    0x09: "tab",
    0x0A: "line break",
    0x0B: "vertical tab",
    0x0C: "form feed",
    0x0D: "carriage return",
    0x1B: "ESC",
    0x7F: "DEL",
}


def _name(ch: str) -> str:
    code = ord(ch)
    name = _C0_NAMES.get(code) or unicodedata.name(ch, "")
    if not name:
        name = "a C1 control" if 0x80 <= code <= 0x9F else "a control character"
    return f"U+{code:04X} ({name.lower() if name.isupper() and len(name) > 4 else name})"


def char_problem(text: str, prose: bool = False) -> str | None:
    """Why ``text`` cannot be used as a study's text, or None.

    ``prose``: a description or a claim's text, where line breaks and tabs are allowed.
    """
    for m in _REFUSED.finditer(text):
        if prose and m.group("layout"):
            continue
        ch = m.group(0)
        where = f"at character {m.start() + 1}" if len(text) > 1 else ""
        return (
            f"holds the control character {_name(ch)} {where}".rstrip()
            + "; text here must be printable (write names and labels in plain characters)"
        )
    return None


def text_problems(doc: Any, path: tuple = ()) -> Iterator[tuple[tuple, str]]:
    """``(key path, message)`` for each key or string of a document holding a character
    :func:`char_problem` refuses (a key's own problem at the key's path)."""
    if isinstance(doc, str):
        prose = bool(path) and path[-1] in PROSE_KEYS
        problem = char_problem(doc, prose)
        if problem:
            yield path, problem
    elif isinstance(doc, dict):
        for k, v in doc.items():
            if isinstance(k, str):
                problem = char_problem(k)
                if problem:
                    yield (*path, terminal(k)), f"the key {problem}"
                    continue
            yield from text_problems(v, (*path, k))
    elif isinstance(doc, list | tuple):
        for i, v in enumerate(doc):
            yield from text_problems(v, (*path, i))


# ---------------------------------------------------------------------------- CSV
#: Leading characters that make a spreadsheet read a cell as a formula (``=cmd|...``,
#: ``+``, ``-``, ``@``, a tab or carriage return before one), and the quote that marks one.
_FORMULA_LEAD = ("=", "+", "-", "@", "\t", "\r", "'")


#: Control characters a CSV cell shows as escapes (a tab, line break or carriage return is
#: kept: the cell is quoted).
_CSV_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def csv_cell(text: str) -> str:
    """A text cell as it is written to a CSV file: prefixed with ``'`` when it starts like a
    formula (or with ``'`` itself, so that :func:`csv_uncell` gives back the original).

    A control character (never in a study's text: refused at load; possibly in a run's
    message, a controller's exception text) is written as its escape (``\\x00``): a
    NUL would make the file one that no reader takes as text."""
    text = _CSV_CONTROL.sub(lambda m: repr(m.group(0))[1:-1], text)
    return "'" + text if text.startswith(_FORMULA_LEAD) else text


def csv_uncell(cell: str) -> str:
    """The text of a cell :func:`csv_cell` wrote (its leading ``'`` removed)."""
    return cell[1:] if cell.startswith("'") else cell


# ---------------------------------------------------------------------------- Markdown
#: Characters Markdown (or HTML inside it) reads as markup: escaped with a backslash, or
#: as an HTML entity where a backslash is not enough (``<``, ``>``, ``&``: HTML).
_MD_ENTITIES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
#: (``_`` between two letters or digits cannot start or end emphasis: ``max_err_z`` is kept)
_MD_SPECIAL = re.compile(r"([\\`*\[\]~]|(?<![^\W_])_|_(?![^\W_]))|([&<>])|(\s+)|^(#)|(\|)")


def markdown(text: str, cell: bool = False) -> str:
    """Text as literal Markdown on one line (safe in a heading, a list item and, with
    ``cell``, a table cell): ``\\ ` * [ ] ~``, a ``_`` that could be emphasis, a leading
    ``#`` and in a cell ``|`` backslash-escaped, ``& < >`` as HTML entities (so no tag, no
    link, no emphasis, no column break), runs of whitespace one space."""

    def one(m: re.Match) -> str:
        if m.group(5):
            return "\\|" if cell else "|"
        if m.group(1) or m.group(4):
            return "\\" + m.group(0)
        if m.group(2):
            return _MD_ENTITIES[m.group(2)]
        return " "

    return _MD_SPECIAL.sub(one, str(text))


# ---------------------------------------------------------------------------- matplotlib
def mathtext_literal(text: str) -> str:
    """User text drawn by matplotlib as written: ``$`` escaped, so never mathtext."""
    return str(text).replace("$", r"\$")


# ---------------------------------------------------------------------------- terminal
_UNPRINTABLE = re.compile(
    "[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff]"
)


def terminal(text: str) -> str:
    """Text as printed to a terminal: every control character (but the line break) shown as
    its escape (``\\x1b``), never sent raw."""
    return _UNPRINTABLE.sub(lambda m: repr(m.group(0))[1:-1], str(text))
