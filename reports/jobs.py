"""What a figure of the report is before it is drawn (:class:`FigJob`), the report's limits on
figures (panels, controllers per figure), and the row accessors every planner shares.

A job is plain data (labels, record paths, summary rows) so that it can go to a worker process;
:mod:`reports.draw` turns its ``kind`` into a figure.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from . import claims as C
from .applies import applies_to, does_not_apply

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


#: Longest slug kept as written; a longer one is cut and told apart by a digest of the text.
SLUG_CHARS = 40


def _slug(text: str) -> str:
    """``text`` as a file-name part: lower-case letters, digits and ``_``. One longer than
    :data:`SLUG_CHARS` is cut there and ends with 6 hex digits of the whole text, so that two
    panels alike in their first 40 characters never name one figure file."""
    slug = re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "x"
    if len(slug) <= SLUG_CHARS:
        return slug
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:6]
    return f"{slug[:SLUG_CHARS].rstrip('_')}_{digest}"


def _reference_label(labels: Mapping[str, Mapping]) -> str:
    # The envelope controller is the one the study compares against; else the first label.
    for lab, row in labels.items():
        if str(row.get("controller") or row.get("controller_name") or "").lower() == "envelope":
            return lab
    for lab in labels:
        if lab.lower().startswith("env"):
            return lab
    return next(iter(labels))


@dataclass
class FigJob:
    """One figure to draw: ``kind`` names a drawing function of
    :data:`reports.figkinds.FIGURES`; ``payload`` is plain data (labels, record paths, summary
    rows), so a job can go to a worker process."""

    name: str
    caption: str
    section: str  # "glance", "paper", "appendix"
    kind: str
    payload: dict = field(default_factory=dict)
    number: int = 0
    width: float = 0.0  # in, once drawn
    height: float = 0.0  # in, once drawn
    #: Sentences the document prints before the figure (what it shows, with numbers).
    lead: list[str] = field(default_factory=list)
    #: What the figure shows, for the sentence that introduces ``lead``.
    lead_what: str = ""


def _lab(r: Mapping, roles) -> str:
    k = roles["label"]
    return str(r.get(k) or "run") if k else "run"


def _rid(r: Mapping) -> str:
    return str(r.get("id") or r.get("run_id") or "")


def _f(v) -> float:
    return float(v) if _is_num(v) else math.nan


#: Panels per trend figure at most (the rest on the next one).
MAX_TREND_PANELS = 9


def display_unit(col: str) -> tuple[str, float]:
    """The unit a report shows a summary column in, and the scale from the summary's: a
    position in mm (``("mm", 1000.0)``), every other metric in its registry unit."""
    unit = C.metric_unit(col)
    return ("mm", 1e3) if unit == "m" else (unit, 1.0)


def metric_label(col: str) -> tuple[str, float]:
    """A summary column as an axis label with its display unit, and the scale to it:
    ``max_err_z`` -> ("max |e_z| (mm)", 1000.0). The words are the metrics registry's axis
    words (:mod:`study.core.metric_registry`), else the column's name."""
    from study.core.metric_registry import component_of, metric_spec

    shown, scale = display_unit(col)
    spec = metric_spec(col)
    words = spec.axis.format(c=component_of(col)) if spec and spec.axis else col.replace("_", " ")
    return (f"{words} ({shown})" if shown else words), scale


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


def _weight(rig: str) -> float:
    """The weight m g (N) of a preset rig (the box's headroom is measured from it)."""
    try:
        from plants.presets import make_rig

        r = make_rig(rig)
        return float(r.mass * r.gravity)
    except Exception:  # a custom rig: headroom from 0
        return 0.0


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _na_note(rows, col: str) -> str:
    """A caption's note naming the controllers a metric does not apply to ("" if none)."""
    need = applies_to(col)
    if need is None:
        return ""
    has = {str(r.get("label")) for r in rows if not does_not_apply(col, r)}
    na = [lab for lab in dict.fromkeys(str(r.get("label")) for r in rows) if lab not in has]
    return f" n/a (no line) for {', '.join(na)}: the metric needs {need}." if na else ""


def record_paths(payload) -> list[str]:
    """The record files (``.npz`` paths) a job's payload names, anywhere inside it."""
    from study.core.nested import leaves

    return [v for v in leaves(payload) if isinstance(v, str) and v.endswith(".npz")]


def without_unkept(jobs: list[FigJob], config: Mapping) -> tuple[list[FigJob], str]:
    """The jobs a study that keeps no record of some runs (``records: none`` or ``failed``)
    can draw, and a note of the others: a figure that needs a record the study chose not to
    keep is left out, not a figure that failed (the summary's figures and tables hold every
    run)."""
    policy = str(config.get("records") or "all")
    if policy == "all":
        return jobs, ""
    kept = [j for j in jobs if all(Path(p).is_file() for p in record_paths(j.payload))]
    n = len(jobs) - len(kept)
    if not n:
        return jobs, ""
    return kept, (
        f"{n} figure(s) of single runs are not drawn: the study keeps no records of "
        + ("its runs" if policy == "none" else "the runs that ended ok")
        + f" (records: {policy}); the summary's figures and tables hold every run."
    )
