"""One look for every figure: IEEE column widths, fonts, and one colour per controller label.

IEEE Transactions columns are 3.5 in (single) and 7.16 in (double) wide; figures are made at
those widths so that their fonts print at the size they are set to (8 pt text, 7 pt ticks).
Colours come from a colour-blind-safe palette (Okabe-Ito); a label keeps its colour across every
figure and every report: the built-in controller families get fixed colours, any other label a
colour chosen by a hash of the label (:func:`home_color`).
"""

from __future__ import annotations

import contextlib
import functools
import re
import zlib
from collections.abc import Iterable, Iterator, Sequence

import matplotlib as mpl
import numpy as np

from study.core.text import mathtext_literal

__all__ = [
    "literal_text",
    "user_texts",
    "SINGLE",
    "DOUBLE",
    "RC",
    "Palette",
    "home_color",
    "style",
    "figsize",
    "text_length",
    "decimate",
    "TARGET_STYLE",
    "LIMIT_STYLE",
    "BAND_ALPHA",
    "SHADE_COLOR",
    "SHADE_ALPHA",
    "MAX_SERIES",
]

#: IEEE column widths, in.
SINGLE = 3.5
DOUBLE = 7.16

RC = {
    "font.size": 8,
    "font.family": "serif",
    "font.serif": ["DejaVu Serif", "Times New Roman", "Times"],
    "mathtext.fontset": "dejavuserif",
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "axes.linewidth": 0.6,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.5,
    "axes.grid": True,
    "legend.frameon": False,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    # No offset text ("1e-6+4.5491e-1") and no multiplier: a tick label says its value. The
    # figure functions choose units (mm, ms) and minimum spans so that the labels stay short.
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-5, 6),
    "pdf.fonttype": 42,  # TrueType in the PDFs, as IEEE's PDF checker wants
    "ps.fonttype": 42,
}

# Okabe-Ito, without yellow (too light on white paper) and black (kept for the target).
_OKABE_ITO = (
    "#0072B2",
    "#D55E00",
    "#009E73",
    "#CC79A7",
    "#E69F00",
    "#56B4E9",
    "#882255",
    "#117733",
)
# Then Paul Tol's muted / extra colours, so that a study of ~17 controllers still gets one
# distinct colour per label before anything repeats.
_EXTRA = (
    "#332288",
    "#CC6677",
    "#44AA99",
    "#999933",
    "#AA4499",
    "#88CCEE",
    "#661100",
    "#6699CC",
    "#DDCC77",
    "#888888",
)
_COLORS = _OKABE_ITO + _EXTRA
#: Fixed colours of the built-in controller families, by label (case-insensitive; a label
#: ``ENV`` and ``envelope`` are the same family). A label that is a family's name, or its name
#: and a space or ``(`` (``envelope (printed 19)``), gets the family's colour in every report.
_KNOWN = {
    "env": "#0072B2",
    "envelope": "#0072B2",
    "mpc": "#D55E00",
    "tmpc": "#009E73",
    "nmpc": "#CC79A7",
    "pid": "#E69F00",
    "lqr": "#56B4E9",
    "pd": "#882255",
}
_FAMILY_COLORS = frozenset(_KNOWN.values())

TARGET_STYLE = {"color": "black", "linestyle": "--", "linewidth": 0.9}
LIMIT_STYLE = {"color": "#444444", "linestyle": ":", "linewidth": 1.0}
BAND_ALPHA = 0.18
SHADE_COLOR = "#BBBBBB"
#: Full-height limit shading (one run): light and under every line, so no line or bound hides.
SHADE_ALPHA = 0.22
#: At most this many data series (controllers) share one axes; more must go to another figure.
MAX_SERIES = 6


def _family(label: str) -> str | None:
    """The built-in family a label names (``"ENV"``, ``"envelope (printed 19)"`` ...), or None
    (``"ENV-2ms"`` is a label of its own)."""
    head = re.split(r"[ (]", label.strip().lower(), maxsplit=1)[0]
    return head if head in _KNOWN else None


def home_color(label: str) -> str:
    """The colour ``label`` asks for, whatever else a report shows: its family's fixed colour
    (:data:`_KNOWN`), else a colour chosen by a hash of the label (stable across runs and
    machines: ``zlib.crc32``, not Python's salted ``hash``) among the colours no family holds."""
    return _probe_order(label)[0]


def _probe_order(label: str) -> list[str]:
    """Every palette colour in the order ``label`` takes them: its home colour first, then the
    colours no family holds (cyclically after it), then the families' colours."""
    fam = _family(label)
    free = [c for c in _COLORS if c not in _FAMILY_COLORS]
    i = zlib.crc32(label.encode("utf-8")) % len(free)
    ring = free[i:] + free[:i] + [c for c in _COLORS if c in _FAMILY_COLORS]
    return [_KNOWN[fam], *ring] if fam is not None else ring


class Palette:
    """Colour per controller label, the same in every report.

    A label gets its :func:`home_color` (a built-in family's fixed colour, else one chosen by
    a hash of the label), so ENV is blue in every study whatever its other controllers. Only
    when two labels of one palette ask for the same colour does the later one (in sorted
    order, for the labels given to the constructor) take the next free colour after it (18
    distinct colours, then they repeat).

    Parameters
    ----------
    labels : iterable of str, optional
        Every label the report will show; given here, the colours do not depend on the order
        in which figures ask for them.
    """

    def __init__(self, labels: Iterable[str] = ()) -> None:
        self._colors: dict[str, str] = {}
        for label in sorted(set(labels), key=lambda s: (_family(s) is None, s)):
            self(label)

    def __call__(self, label: str) -> str:
        if label in self._colors:
            return self._colors[label]
        used = set(self._colors.values())
        order = _probe_order(label)
        color = next((c for c in order if c not in used), None)
        if color is None:  # every colour taken: they repeat
            color = order[len(self._colors) % len(order)]
        self._colors[label] = color
        return color

    def colors(self) -> dict[str, str]:
        """Label -> colour, for every label seen so far."""
        return dict(self._colors)


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Context in which figures get the paper style (matplotlib rcParams, restored after)."""
    with mpl.rc_context(RC):
        yield


def figsize(
    width: str | float = "single", aspect: float = 0.62, rows: int = 1
) -> tuple[float, float]:
    """Figure size (in) at an IEEE column width.

    Parameters
    ----------
    width : {"single", "double"} or float
        Column width, or a width in inches.
    aspect : float
        Height / width of one row of axes.
    rows : int
        Number of rows of axes stacked vertically.
    """
    w = {"single": SINGLE, "double": DOUBLE}.get(width, width) if isinstance(width, str) else width
    if isinstance(w, str):
        raise ValueError(f"width must be 'single', 'double' or inches, got {width!r}")
    row_h = (SINGLE if w > SINGLE else w) * aspect
    # A lone short row (one DOF, one motor) still needs room for the legend above it.
    return float(w), float(max(row_h * rows + 0.15, 1.9))


def text_length(text: str, size: str | float = "font.size") -> float:
    """The length (in) of ``text`` set in the paper style at ``size`` (points, or an rcParams
    key such as ``"axes.labelsize"``): what a figure must leave room for, e.g. a y label
    along a short axes."""
    with style():
        pt = float(mpl.rcParams[size]) if isinstance(size, str) else float(size)
        fonts = tuple((k, repr(mpl.rcParams[k])) for k in _FONT_KEYS)
    # Under literal_text a user's "$" is escaped, which changes the outline: part of the key.
    return _text_length(text, pt, fonts, tuple(_LITERAL))


#: The settings a text's outline depends on (with its string and size): the key of
#: :func:`_text_length`'s memory.
_FONT_KEYS = (
    "font.family",
    "font.serif",
    "font.style",
    "font.variant",
    "font.weight",
    "font.stretch",
    "mathtext.fontset",
    "mathtext.default",
    "text.usetex",
)


#: The user texts :func:`literal_text` draws as written now (innermost last).
_LITERAL: list[tuple[str, ...]] = []


@functools.lru_cache(maxsize=4096)
def _text_length(text: str, pt: float, fonts: tuple, literal: tuple = ()) -> float:
    """:func:`text_length` of ``text`` at ``pt`` points under the font settings ``fonts``.
    Remembered: the extents of a text's glyph outlines take ~10-30 ms to compute (every
    Bezier segment's extrema), and a report asks for the same legend entries in figure after
    figure."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    with style():
        path = TextPath((0, 0), text, size=pt, prop=FontProperties())
    return float(path.get_extents().width) / 72.0


def decimate(n: int, max_points: int = 2000) -> slice:
    """A slice that keeps at most about ``max_points`` of ``n`` samples (and the last one).

    Long runs at 1 kHz have tens of thousands of samples per line; plotting every one makes
    big vector files and slow reports without changing what the eye sees.
    """
    step = max(1, int(np.ceil(n / max_points)))
    return slice(0, n, step)


# ---------------------------------------------------------------------------- user text
def user_texts(payload) -> list[str]:
    """Every string of a figure's payload (its labels, cases, titles: the study's text)."""
    if isinstance(payload, str):
        return [payload]
    if isinstance(payload, dict):
        return [t for k, v in payload.items() for x in (k, v) for t in user_texts(x)]
    if isinstance(payload, list | tuple):
        return [t for v in payload for t in user_texts(v)]
    return []


@contextlib.contextmanager
def literal_text(texts: Sequence[str]) -> Iterator[None]:
    """While drawing a figure, the user's ``texts`` (controller and case labels, ...) are
    drawn as written wherever they appear (a legend, a title, a tick label, inside one of
    the figure's own labels): their ``$`` escaped (:func:`study.core.text.mathtext_literal`),
    so that a label ``$\\frac{`` is never mathtext, which would fail the figure. The
    figures' own mathtext (``$z$ (m)``) is kept. Applied where matplotlib reads every text
    it lays out or draws (``Text._preprocess_math``), so no figure can miss it."""
    users = sorted({t for t in texts if "$" in t}, key=len, reverse=True)
    if not users:
        yield
        return
    from matplotlib.text import Text

    pattern = re.compile("|".join(map(re.escape, users)))
    original = Text._preprocess_math

    def preprocess(self, s):
        if isinstance(s, str) and "$" in s:
            s = pattern.sub(lambda m: mathtext_literal(m.group(0)), s)
        return original(self, s)

    Text._preprocess_math = preprocess
    _LITERAL.append(tuple(users))
    try:
        yield
    finally:
        _LITERAL.pop()
        Text._preprocess_math = original
