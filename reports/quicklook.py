"""A quick look at one run record: ``cdr-study plot RUN.npz``.

One figure (double-column width) with four groups of panels, drawn by the figure functions of
:mod:`reports.figures`: the trajectory against the target, the tracking error with the
envelope band (where the controller has one) and the return (settle) instants, the generalised force
against the box (commanded and delivered), and the cable tensions against their limits. To the
screen, or to a file (``.png``, ``.pdf``, ``.svg``).
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from study.core.bands import BAND, BAND_ANGLE
from study.core.record import Record, foreign
from study.core.resultsio import atomic_write, check_target

from . import figures as F
from .errors import ReportError
from .style import DOUBLE, literal_text, style, user_texts

__all__ = ["quicklook", "load_record", "plot_record", "FORMATS"]

#: File types ``--out`` may name.
FORMATS = (".png", ".pdf", ".svg")


def load_record(path: str | Path) -> Record:
    """Read a record, or raise :class:`ReportError` saying what is wrong with the file."""
    path = Path(path)
    if not path.is_file():
        raise ReportError(f"{path}: no such record (expected a .npz written by cdr-study)")
    if not zipfile.is_zipfile(path):
        raise ReportError(f"{path}: not a .npz record (expected one written by cdr-study)")
    try:
        rec = Record.load(path)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ReportError(
            f"{path}: not a run record ({type(exc).__name__}: {exc}); expected a .npz "
            "written by `cdr-study simulate` or `cdr-study run`"
        ) from None
    why = foreign(path, rec.meta)  # a results folder's record must be that folder's run
    if why is not None:
        raise ReportError(f"{path}: not a run of its results folder: {why}")
    missing = [k for k in ("t", "x", "xd", "w_cmd", "w_applied", "tension") if k not in rec.arrays]
    if missing:
        raise ReportError(f"{path}: record lacks {', '.join(missing)}: not a run record")
    if rec.t.size < 2:
        raise ReportError(f"{path}: the record has {rec.t.size} sample(s), nothing to plot")
    return rec


def quicklook(
    record: Record,
    *,
    band: float = BAND,
    band_angle: float = BAND_ANGLE,
    fig: Figure | None = None,
) -> Figure:
    """Trajectory, error with the envelope, force against the limits and tensions of one run.

    Parameters
    ----------
    record : Record
    band : float, m
        Band for the return marks (settle) on the error panels of a position DOF (the
        study's ``metrics.band``).
    band_angle : float, rad
        The same for an angle DOF of a rigid platform (``metrics.band_angle``).
    fig : Figure, optional
        Draw into this figure (e.g. a pyplot figure, to show it on screen).

    Returns
    -------
    Figure
        Double-column width; panels labelled (a), (b), ... across the whole figure.
    """
    n_dof = record.x.shape[1]
    n_cables = record.tension.shape[1]
    rows_force = n_dof
    rows_tension = 1 if n_cables == 1 else (n_cables + 1) // 2
    # Each group: ~1 in for its title, time axis and legend, ~1.1 in per row of panels.
    height = 0.3 + 2 * 1.0 + 1.1 * (max(n_dof, 1) + max(rows_force, rows_tension))
    label = F.record_label(record)
    with style():
        if fig is None:
            fig = Figure(figsize=(DOUBLE, height), layout="constrained")
        else:
            fig.set_size_inches(DOUBLE, height)
            fig.set_layout_engine("constrained")
        (traj, err), (force, ten) = fig.subfigures(2, 2)
        marks = {label: F.settle_instants(record, band, band_angle)}
        one = {label: record}
        F.plot_trajectory(one, fig=traj, title="trajectory")
        F.plot_error(one, marks=marks, envelope=True, fig=err, title="tracking error")
        lo, hi = record.arrays.get("box_lower"), record.arrays.get("box_upper")
        boxed = any(b is not None and np.isfinite(b).any() for b in (lo, hi))
        title = "generalised force and the box" if boxed else "generalised force"
        F.plot_control_input(one, fig=force, title=title)
        F.plot_tensions(one, fig=ten, title="cable tensions")
        _relabel(fig)
        name = ((record.meta or {}).get("scenario") or {}).get("name") or ""
        case = (record.meta or {}).get("case") or ""
        status = "" if record.status == "ok" else f", status {record.status}"
        run = f"{label} / {case}" if case else label  # named as the run's line names it
        fig.suptitle(f"{name}: {run}{status}" if name else f"{run}{status}")
    return fig


def _relabel(fig: Figure) -> None:
    """Panel labels (a), (b), ... across the whole figure, not restarting in each group."""
    axes = [ax for ax in fig.get_axes() if ax.get_visible()]
    for i, ax in enumerate(axes):
        old = re.sub(r"^\([a-z]\)\s*", "", ax.get_title(loc="left"))
        ax.set_title(f"({chr(ord('a') + i)}) {old}".strip(), loc="left", pad=2)


def plot_record(
    path: str | Path,
    *,
    out: str | Path | None = None,
    band: float = BAND,
    band_angle: float = BAND_ANGLE,
) -> Path | None:
    """What ``cdr-study plot`` does: draw one record to a file, or show it on screen.

    Returns
    -------
    Path or None
        The file written, or None when the figure was shown.

    Raises
    ------
    ReportError
        A missing or unreadable record, an ``out`` of an unknown type, or no screen to show on.
    """
    if not band > 0:
        raise ReportError(f"--band: expected a positive number of metres, got {band}")
    if not band_angle > 0:
        raise ReportError(f"--band-angle: expected a positive number of radians, got {band_angle}")
    if out is not None:
        out = Path(out)
        if out.suffix.lower() not in FORMATS:
            raise ReportError(
                f"--out {out}: expected a file ending in {', '.join(FORMATS)}, got "
                f"{out.suffix or 'no extension'}"
            )
    if out is not None:
        check_target(out)  # a link, a folder, a FIFO: refused before anything is drawn
    rec = load_record(path)
    if out is not None:
        import io

        with literal_text(user_texts(rec.meta)):  # the record's labels and names as written
            fig = quicklook(rec, band=band, band_angle=band_angle)
            buf = io.BytesIO()
            with style():
                fig.savefig(buf, dpi=200, format=out.suffix.lower()[1:])
        out.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write(out, buf.getvalue())  # never through a link (check_target)
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend().lower()
    if backend in ("agg", "pdf", "svg", "ps", "cairo", "template") or backend.endswith("inline"):
        raise ReportError(
            f"no screen to show the figure on (matplotlib backend {backend!r}); "
            "write it to a file with --out fig.png"
        )
    with literal_text(user_texts(rec.meta)):
        fig = plt.figure()
        quicklook(rec, band=band, band_angle=band_angle, fig=fig)
        plt.show()
    return None
