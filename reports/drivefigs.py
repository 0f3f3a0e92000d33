"""Figures of what the drive did: the cable tensions against their limits and the motors'
torque index against the rated torque (the paper's Figs. 6, 9, 12).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from study.core.record import Record

from .figbase import (
    Records,
    _as_mapping,
    _end_time,
    _finish_time_figure,
    _finite_any,
    _fit,
    _Key,
    _limit_line,
    _new_figure,
    _panel_labels,
    _proxy_line,
    _require_series,
    _y_ticks,
)
from .style import (
    LIMIT_STYLE,
    Palette,
    decimate,
    figsize,
    style,
)


def plot_tensions(
    records: Records,
    *,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
) -> Figure:
    """Cable tensions over time, one axes per cable, one line per controller (Figs. 8, 11,
    14, 15), with the tension limits (``tension_upper``, and ``tension_lower`` when above 0 N)
    drawn where finite. At most :data:`MAX_SERIES` records."""
    recs = _as_mapping(records)
    _require_series(recs, "plot_tensions")
    palette = palette or Palette()
    m = next(iter(recs.values())).tension.shape[1]
    ncols = 1 if m == 1 else 2
    nrows = int(np.ceil(m / ncols))
    key = _Key()
    with style():
        if fig is None:
            fig = Figure(
                figsize=figsize(width, 0.42 if ncols == 1 else 0.55, rows=nrows),
                layout="constrained",
            )
        axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
        for j in range(nrows * ncols, m, -1):  # no empty panel for an odd number of cables
            fig.delaxes(axes.flat[j - 1])
        for j in range(m):
            ax = axes.flat[j]
            drawn: list[np.ndarray] = []
            data = []
            for label, rec in recs.items():
                sl = decimate(rec.t.size)
                t = rec.t[sl]
                ax.plot(t, rec.tension[sl, j], color=palette(label), label=label, zorder=2)
                key.controller(label, palette(label))
                data.append(rec.tension[sl, j])
                up, lo = rec.tension_upper[sl, j], rec.tension_lower[sl, j]
                # One limit line per distinct bound, not one per run sharing it.
                for b in (up, lo):
                    if b is lo and not (_finite_any(lo) and np.nanmax(lo) > 0):
                        continue
                    if not any(o.shape == b.shape and np.array_equal(o, b) for o in drawn):
                        _limit_line(ax, t, b, "tension limit")
                        drawn.append(b)
                        if _finite_any(b):
                            data.append(b)
                            key.style("tension limit", _proxy_line(**LIMIT_STYLE))
            ax.set_ylabel(f"$F_{{{j + 1}}}$ (N)")
            ax.set_title(f"cable {j + 1}", loc="left", pad=2)
            _fit(ax, data, min_span=1.0)
            ax.set_xlim(0.0, _end_time(recs))
        shown = [ax for ax in axes.flat if ax in fig.axes]
        for ax in shown:
            _y_ticks(ax)
        for ax in shown[-ncols:]:
            ax.set_xlabel("time (s)")
            ax.xaxis.set_tick_params(labelbottom=True)
        _panel_labels(shown)
        if title:
            fig.suptitle(title)
        key.draw(fig)
    return fig


def has_torque_index(rec: Record) -> bool:
    """True when the record has a motor torque index: its tension limit came from a motor
    torque (has a drum radius), or its plant has a drive that recorded ``torque_index``."""
    if "torque_index" in rec.arrays:
        return True
    tl = ((rec.meta or {}).get("limits") or {}).get("tension") or {}
    return bool(tl.get("drum_radius"))


def _drive_winch(rec: Record) -> dict | None:
    """The drive's winch description (``meta["rig"]["drive"]["winch"]``), or None."""
    return (((rec.meta or {}).get("rig") or {}).get("drive") or {}).get("winch")


def _index_of(rec: Record, sl: slice, j: int) -> np.ndarray:
    """Motor ``j``'s torque index on ``sl``: as the drive recorded it (the motor's own torque),
    else from the tension through the drum (a torque-derived tension limit, no drive)."""
    if "torque_index" in rec.arrays:
        return np.asarray(rec.arrays["torque_index"], float)[sl, j]
    return torque_index(rec, rec.tension[sl, j])


def _driver_limit_index(rec: Record, t: np.ndarray) -> np.ndarray:
    """The drive's torque limit as an index (%) on ``t`` (linear between a battery schedule's
    points, constant beyond them); NaN without a drive."""
    w = _drive_winch(rec)
    if not w:
        return np.full(t.shape, np.nan)
    tm, rated = w.get("torque_max"), float(w.get("rated_torque") or 1.01)
    if isinstance(tm, dict):
        tau = np.interp(t, np.asarray(tm["times"], float), np.asarray(tm["values"], float))
    else:
        tau = np.full(t.shape, float(np.max(tm)))
    return 100.0 * tau / rated


#: The torque index of the rated torque, %.
RATED_INDEX = 100.0


def torque_index(rec: Record, tension: np.ndarray) -> np.ndarray:
    """Motor torque index, percent of the rated torque: ``100 F r / T_rated``.

    Parameters
    ----------
    tension : (..., n_cables) array, N

    Returns
    -------
    (..., n_cables) array, %
    """
    tl = rec.meta["limits"]["tension"]
    r = float(tl["drum_radius"])
    rated = float(tl.get("rated_torque") or 1.01)
    return 100.0 * np.asarray(tension, float) * r / rated


def plot_torque_index(
    records: Records,
    *,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
) -> Figure:
    """Motor torque index over time, one axes per motor (the paper's Figs. 6, 9, 12).

    A run with a drive draws the index its motors recorded (``torque_index``, the motor's own
    torque, friction and drum inertia included) and its driver's torque limit (following the
    battery); a run whose tension limit comes from a motor torque draws ``100 F r / T_rated``
    and that limit as an index. The rated torque (100 %) is drawn where the data reach a
    quarter of it; further off, the panel's right title says so (a line at 100 % would
    flatten a 10 % index into the axis).

    Raises
    ------
    ValueError
        When no record has a torque index (see :func:`has_torque_index`), or more than
        :data:`MAX_SERIES`.
    """
    recs = {k: r for k, r in _as_mapping(records).items() if has_torque_index(r)}
    if not recs:
        raise ValueError(
            "no record has a torque index: no drive and no torque limit "
            "(meta['limits']['tension']['drum_radius'])"
        )
    _require_series(recs, "plot_torque_index")
    palette = palette or Palette()
    m = next(iter(recs.values())).tension.shape[1]
    key = _Key()
    with style():
        # Rows tall enough for the y label of each (one motor: the legend needs the room).
        fig, axes = _new_figure(fig, m, width=width, aspect=0.34 if m == 1 else 0.42)
        for j in range(m):
            ax = axes[j, 0]
            drawn: list[tuple[np.ndarray, bool]] = []
            data = []
            limits = []
            for label, rec in recs.items():
                sl = decimate(rec.t.size)
                t = rec.t[sl]
                idx = _index_of(rec, sl, j)
                ax.plot(t, idx, color=palette(label), label=label, zorder=2)
                key.controller(label, palette(label))
                data.append(idx)
                tl = ((rec.meta or {}).get("limits") or {}).get("tension") or {}
                if tl.get("drum_radius"):  # the controller's torque-derived tension limit
                    up, always = torque_index(rec, rec.tension_upper[sl, j]), True
                else:  # the driver's torque limit
                    up, always = _driver_limit_index(rec, t), False
                if _finite_any(up) and not any(np.array_equal(b, up) for b, _ in drawn):
                    drawn.append((up, always))
                    limits.append((t, up, always))
            peak = max((float(np.nanmax(np.abs(d))) for d in data if _finite_any(d)), default=0.0)
            for t, up, always in limits:
                # A driver's limit far above the data (a 300 % peak against a 10 % index) is
                # not drawn: it would flatten the data into the axis.
                if always or np.nanmin(up) <= 4.0 * max(peak, 1e-12):
                    _limit_line(ax, t, up, "torque limit")
                    data.append(up)
                    key.style("torque limit", _proxy_line(**LIMIT_STYLE))
            if peak >= 0.25 * RATED_INDEX:
                rated = {**LIMIT_STYLE, "linestyle": "--", "linewidth": 0.8}
                ax.axhline(RATED_INDEX, **rated, zorder=2.5, gid="guide", label="rated torque")
                data.append(np.array([RATED_INDEX]))
                key.style("rated torque", _proxy_line(**rated))
            else:
                ax.set_title(f"peak {peak:.0f} % of rated", loc="right", fontsize="small")
            ax.set_ylabel(f"motor {j + 1} index (%)")
            _fit(ax, data, min_span=2.0)
            ax.set_xlim(0.0, _end_time(recs))
        _finish_time_figure(fig, axes, title, key)
    return fig
