"""The one legend of a time-series figure (reports.figbase._Key) stays compact: one entry per
controller and each style once, as many columns as the measured entries fit, and the notes on
who never left the band or never came back said once where every DOF has the same runs."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from figrules import check_figure  # noqa: E402
from test_reports import synthetic  # noqa: E402

from reports import figures as F  # noqa: E402
from reports.style import Palette  # noqa: E402


def _rec(label, err, envelope=False):
    r = synthetic(label, envelope=envelope)
    r.arrays["x"] = r.arrays["xd"] + np.column_stack((err, err))
    return r


def _share(fig, leg):
    bb = leg.get_window_extent(fig.canvas.get_renderer())
    return bb.width * bb.height / (fig.bbox.width * fig.bbox.height)


def test_the_comparison_legend_of_nine_entries_stays_well_under_a_fifth():
    """Section 4b's comparison in a short run: two controllers in the band throughout (one
    on the other's curve: dashed), one never back, on both DOFs; a band, limit strips."""
    t = synthetic().t
    recs = {
        "ENV 1 ms": _rec("ENV 1 ms", np.zeros(t.size), envelope=True),
        "MPC (preview)": _rec("MPC (preview)", np.full(t.size, 1e-5)),
        "ENV 10 ms": _rec("ENV 10 ms", 0.4 * t / t[-1]),
    }
    marks = {lab: F.settle_instants(r, 0.01) for lab, r in recs.items()}
    fig = F.plot_comparison(recs, marks=marks, palette=Palette())
    assert not check_figure(fig)
    (leg,) = fig.legends
    texts = [t.get_text() for t in leg.get_texts()]
    assert len(texts) == 9, texts
    assert "not back in band (ENV 10 ms)" in texts  # not "x: ENV 10 ms; z: ENV 10 ms"
    assert "in band throughout (ENV 1 ms, MPC (preview))" in texts
    assert _share(fig, leg) < 0.15


def test_the_notes_name_the_dofs_where_their_runs_differ():
    from reports.figbase import _Key

    key = _Key()
    for lab in ("A", "B", "C"):
        key.controller(lab, "#000000")
    for dof, lab in (("x", "A"), ("z", "A"), ("z", "B")):
        key.returned(lab, dof, np.nan)
    key.returned("C", "x", 1.0)
    assert key._who(key.not_back) == "x: A; z: A, B"
    key.returned("B", "x", np.nan)
    assert key._who(key.not_back) == "A, B"  # the same on every DOF: said once
