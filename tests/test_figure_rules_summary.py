"""The summary figures (at a glance, robustness, headroom map) against the figure rules on the
shapes the short report build met (tests/test_report_build.py): one controller, differences
far inside the margin, many decades of levels in a narrow panel, ties in the headroom map."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from figrules import check_figure  # noqa: E402

from reports import glance as G  # noqa: E402

METRICS = [("max_err_z", "max |e_z| (mm)", 1e3, "mm"), ("settle_z", "return (s)", 1.0, "s")]


# ---------------------------------------------------------------------------- at a glance
def test_a_one_controller_glance_passes_the_figure_rules():
    """One row: the y label fits along the rows (the figure is tall enough for it) and the
    categorical y axis declares its span (one row fills none of it)."""
    fig = G.plot_glance([("ENV 1 ms", {"max_err_z": 0.455, "settle_z": 5.0})], METRICS, "ENV 1 ms")
    assert not check_figure(fig)
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert ax._min_span["y"] == hi - lo


def test_a_one_metric_one_controller_glance_passes_the_figure_rules():
    fig = G.plot_glance([("PD", {"max_err_z": 0.0174})], METRICS[:1], "PD")
    assert not check_figure(fig)
