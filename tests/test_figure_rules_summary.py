"""The summary figures (at a glance, robustness, headroom map) against the figure rules on the
shapes the short report build met (tests/test_report_build.py): one controller, differences
far inside the margin, many decades of levels in a narrow panel, ties in the headroom map."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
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


# ---------------------------------------------------------------------------- robustness
def _families():
    from reports.robustness import effect_families

    stds = (1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 1e-3)
    cases = [{"label": "ideal", "set": {}}]
    cases += [{"label": f"n{v}", "set": {"effects": {"sensor": {"position_std": v}}}} for v in stds]
    cases += [{"label": f"d{v}", "set": {"effects": {"sensor": {"delay": v}}}} for v in (1, 3, 10)]
    cases += [
        {"label": f"m{v}", "set": {"effects": {"model": {"mass_fraction": v}}}} for v in (0.1, 0.2)
    ]
    cases += [
        {"label": f"a{v}", "set": {"effects": {"model": {"anchor_offset": [v, 0.0]}}}}
        for v in (0.01, 0.03)
    ]
    return cases, effect_families(cases)


def _robust_rows(cases, value):
    """Two controllers over every case: ``value(case index, controller index)`` in metres."""
    return [
        {"label": lab, "case": c["label"], "status": "ok", "max_err_z": value(i, k)}
        for i, c in enumerate(cases)
        for k, lab in enumerate(("ENV", "MPC"))
    ]


def test_robustness_values_within_the_margin_are_not_zoomed_into():
    """Errors of ~0.5 um that differ by 0.1 um (a short run): the axis keeps 2 margins (the
    resolution, 0.1 mm), the ticks stay short, the span is declared."""
    from reports.robustness import plot_robustness

    cases, fams = _families()
    _not_zoomed(plot_robustness(_robust_rows(cases, _tiny), "max_err_z", fams))


def _tiny(i, k):
    return 5e-7 + 1e-7 * k


def _not_zoomed(fig):
    assert not check_figure(fig)
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert hi - lo >= 2 * 0.1 and ax._min_span["y"] == hi - lo  # mm
        assert lo >= -0.05 * (hi - lo)  # an error is never drawn below 0 (but for a sliver)


def test_robustness_axis_keeps_the_claims_relative_margin():
    from reports.robustness import plot_robustness

    cases, fams = _families()
    rows = _robust_rows(cases, lambda i, k: 0.455 + 1e-6 * i + 2e-6 * k)
    fig = plot_robustness(rows, "max_err_z", fams, margins={"max_err_z": (0.0, 0.02)})
    assert not check_figure(fig)
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert hi - lo >= 2 * 0.02 * 455  # 2 margins of 2 % of 455 mm


def test_robustness_axis_wider_than_the_margin_declares_no_minimum():
    """Data spread over many margins: the axis is the data's, the fill rule applies."""
    from reports.robustness import plot_robustness

    cases, fams = _families()
    fig = plot_robustness(_robust_rows(cases, lambda i, k: 0.01 * (1 + k)), "max_err_z", fams)
    assert not check_figure(fig)
    assert all("y" not in ax._min_span for ax in fig.axes)


def test_robustness_margin_rule_planted_out_is_caught(monkeypatch):
    """Plant the old rule (no margin) back: the short run's axis zooms into 1e-7 m."""
    from reports import robustness as RB

    monkeypatch.setattr(RB, "margin_floor", lambda *a, **k: 0.0)
    cases, fams = _families()
    with pytest.raises(AssertionError):
        _not_zoomed(RB.plot_robustness(_robust_rows(cases, _tiny), "max_err_z", fams))


def test_robustness_many_decades_in_a_narrow_panel_are_thinned():
    """Nine levels in a quarter of the page: every other level is labelled, none overlap,
    and an x label wider than its panel goes on two lines."""
    from reports.robustness import plot_robustness

    cases, fams = _families()
    fig = plot_robustness(_robust_rows(cases, lambda i, k: 0.01 * (1 + k) + 1e-3 * i), "max_err_z",
                          fams)  # fmt: skip
    assert not check_figure(fig)
    noise = fig.axes[0]
    shown = [t.get_text() for t in noise.get_xticklabels()]
    assert len(noise.get_xticks()) == 9 and shown[0] == "off" and 2 <= sum(map(bool, shown)) < 9
    assert all(t.get_window_extent().x1 <= fig.bbox.x1 for ax in fig.axes for t in [ax.xaxis.label])


def test_robustness_thinning_planted_out_is_caught(monkeypatch):
    from reports import robustness as RB

    monkeypatch.setattr(RB, "_fit_x_texts", lambda fig, axes: None)
    cases, fams = _families()
    fig = RB.plot_robustness(
        _robust_rows(cases, lambda i, k: 0.01 * (1 + k) + 1e-3 * i), "max_err_z", fams
    )
    assert any("overlaps x tick" in p for p in check_figure(fig))


def test_robustness_x_label_wider_than_its_panel_goes_on_two_lines():
    """The last panel of a row, its label wider than the panel: without the second line it
    runs off the figure's right edge."""
    from reports.robustness import Family, plot_robustness

    cases, fams = _families()
    last = fams[-1]
    fams[-1] = Family("effects.model.anchor_offset_of_every_winch_outlet", last.cases, last.levels)
    fig = plot_robustness(_robust_rows(cases, lambda i, k: 0.01 * (1 + k)), "max_err_z", fams)
    assert not check_figure(fig)
    assert fig.axes[3].get_xlabel().count("\n") == 1


# ---------------------------------------------------------------------------- headroom map
def _cell_rgb(fig, ax, i, j):
    """The drawn colour (RGB, 0..255) at the centre of cell (row i, column j), the cell's
    text aside (sampled a quarter of a cell off its centre)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())
    x, y = ax.transData.transform((j - 0.3, i - 0.3))
    return tuple(int(c) for c in img[int(round(img.shape[0] - y)), int(round(x)), :3])


def _headroom(within):
    import numpy as np

    # reference better by 2 mm; a tie of 0.05 mm inside a 0.1 mm margin; the design better
    err = np.array([[2.0, 0.05, -1.5]])
    ret = np.array([[0.3, -0.2, 0.004]])  # s; the last inside 0.01 s
    w = [np.full((1, 3), 0.1), np.full((1, 3), 0.01)] if within else None
    return G.plot_headroom_map(
        [0.02, 0.2, 2.0], ["MPC"], [err, ret], ["max |e|", "return time"], ["mm", "s"], "ENV",
        within=w,
    )  # fmt: skip


def test_headroom_map_draws_a_tie_grey_and_says_equal():
    fig = _headroom(within=True)
    assert not check_figure(fig)
    err_ax, ret_ax = (ax for ax in fig.axes if ax.get_label() != "<colorbar>")
    grey = tuple(int(G.TIE_CELL[k : k + 2], 16) for k in (1, 3, 5))
    assert _cell_rgb(fig, err_ax, 0, 1) == grey  # 0.05 mm within 0.1 mm
    assert _cell_rgb(fig, ret_ax, 0, 2) == grey  # 4 ms within 10 ms
    for ax, j in ((err_ax, 0), (err_ax, 2), (ret_ax, 0), (ret_ax, 1)):
        r, g, b = _cell_rgb(fig, ax, 0, j)
        assert max(r, g, b) - min(r, g, b) > 40, (r, g, b)  # a win or a loss: red or blue
    texts = [t.get_text() for t in err_ax.texts]
    assert texts == ["+2", "equal", "-1.5"]


def test_headroom_map_without_margins_has_no_tie():
    fig = _headroom(within=False)
    err_ax = fig.axes[0]
    r, g, b = _cell_rgb(fig, err_ax, 0, 1)
    assert (r, g, b) != tuple(int(G.TIE_CELL[k : k + 2], 16) for k in (1, 3, 5))
    assert "equal" not in [t.get_text() for t in err_ax.texts]
