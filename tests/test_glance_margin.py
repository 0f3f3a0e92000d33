"""Issue 24 item 3 (figures): no glance figure zooms a difference inside the claim's margin
into a result. Differences within the margin read "equal within the margin" (grey), and the
comparison axis spans at least 2 margins."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

from reports import glance as G  # noqa: E402

METRICS = [("max_err_z", "max |e_z| (mm)", 1e3, "mm"), ("settle_z", "return (s)", 1.0, "s")]
MARGINS = {"max_err_z": (1e-4, 0.0), "settle_z": (0.01, 0.0)}  # 0.1 mm, 0.01 s


def _runs():
    # Fig. 3 of the issue: 455 mm errors that differ by 0.0002 mm, returns by 2 ms
    base = 0.455
    return [
        ("ENV 1 ms", {"max_err_z": base, "settle_z": 5.000}),
        ("MPC (preview)", {"max_err_z": base + 2e-7, "settle_z": 5.002}),
        ("MPC (no preview)", {"max_err_z": base - 3e-8, "settle_z": 4.998}),
        ("tension MPC", {"max_err_z": base + 5e-5, "settle_z": 5.009}),
    ]


def _texts(ax):
    return [(t.get_text(), t.get_color()) for t in ax.texts]


def _check(fig, margins_display):
    for ax, m in zip(fig.axes, margins_display, strict=True):
        texts = [t for t, _ in _texts(ax) if t not in ("never",)]
        assert texts and all(t == "equal within the margin" for t in texts), texts
        assert all(c == G.TIE_GREY for t, c in _texts(ax) if t == "equal within the margin")
        lo, hi = ax.get_xlim()
        assert hi - lo >= 2 * m, (lo, hi, m)


def test_inside_the_margin_reads_equal_and_is_not_zoomed():
    fig = G.plot_glance(_runs(), METRICS, "ENV 1 ms", margins=MARGINS)
    _check(fig, [0.1, 0.01])  # display units: mm, s


def test_default_margin_is_the_resolution():
    fig = G.plot_glance(_runs(), METRICS, "ENV 1 ms")  # 0.1 mm, 0.01 s, 1 %: wider still
    _check(fig, [0.1, 0.01])


def test_planted_bug_ignoring_the_margin_is_caught(monkeypatch):
    """Plant the old behaviour (the margin ignored: zero) and show the check fails."""
    monkeypatch.setattr(G, "_margin_parts", lambda col, margins: (0.0, 0.0))
    fig = G.plot_glance(_runs(), METRICS, "ENV 1 ms", margins=MARGINS)
    with pytest.raises(AssertionError):
        _check(fig, [0.1, 0.01])


def test_outside_the_margin_still_reads_as_a_result():
    runs = [("ENV 1 ms", {"max_err_z": 0.010}), ("MPC (preview)", {"max_err_z": 0.012})]
    fig = G.plot_glance(runs, METRICS[:1], "ENV 1 ms", margins=MARGINS)
    assert _texts(fig.axes[0]) == [("+2.00 mm", G._WIN)]
