"""What the plant received outside its limits, in the report (issue 24 item 5): the control-input
figure hatches where the delivered force left the box (study.runs.excess's definition, called,
not restated), its caption and the tension figure's give the summary's times and largest
excesses, and the results tables carry the excess columns (n/a where a run has no such limit).
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from figrules import check_figure  # noqa: E402
from test_reports import DT, synthetic  # noqa: E402

import study.runs.excess as X  # noqa: E402
from reports import figures as F  # noqa: E402
from reports.appendix import left_limits_text  # noqa: E402
from reports.plan import box_excess_words, tension_excess_words  # noqa: E402
from reports.tables import results_tables  # noqa: E402
from reports.timefigs import EXCESS_KEY  # noqa: E402
from study.runs.excess import limit_excess_metrics  # noqa: E402

#: The synthetic run's delivered z force: above the 29.42 N bound over 1.0-1.4 s (by 0.18 N),
#: below the 28.9 N bound over 2.0-2.1 s (by 0.2 N); on the bound elsewhere (29.4 N, inside).
ABOVE, BELOW = (1.0, 1.4), (2.0, 2.1)


def _leaving() -> object:
    rec = synthetic("ENV")
    w = rec.w_applied.copy()
    k = np.round(rec.t / DT).astype(int)
    w[(k >= 100) & (k < 140), 1] = 29.6
    w[(k >= 200) & (k < 210), 1] = 28.7
    rec.arrays["w_applied"] = w
    return rec


def _marks(ax) -> list[tuple[float, float]]:
    """The hatched intervals of an axes, (start, end) in s."""
    out = []
    for coll in ax.collections:
        if coll.get_gid() == "limit-excess":
            for path in coll.get_paths():
                xs = path.vertices[:, 0]
                out.append((float(xs.min()), float(xs.max())))
    return sorted(out)


def _assert_marks_the_excess(fig) -> None:
    ax_x, ax_z = fig.axes[:2]
    assert _marks(ax_x) == []  # x has no box: nothing to leave
    marks = _marks(ax_z)
    assert len(marks) == 2
    assert np.allclose(marks, [ABOVE, BELOW], atol=1e-9), marks
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert EXCESS_KEY in legend


def test_the_control_input_figure_hatches_where_the_delivered_force_left_the_box():
    rec = _leaving()
    fig = F.plot_control_input({"ENV": rec, "PD": synthetic("PD", seed=1)})
    _assert_marks_the_excess(fig)
    assert not check_figure(fig)
    # the hatched time is the summary's box_excess_time_z: one definition
    m = limit_excess_metrics(rec, ["x", "z"], DT)
    hatched = sum(b - a for a, b in _marks(fig.axes[1]))
    assert hatched == pytest.approx(m["box_excess_time_z"]) and m["box_excess_time_z"] > 0
    # a run that keeps its box (on the bound is inside) gets no hatching, nor a legend entry
    kept = F.plot_control_input(synthetic("ENV"))
    assert not any(_marks(ax) for ax in kept.axes)
    assert EXCESS_KEY not in [t.get_text() for leg in kept.legends for t in leg.get_texts()]


def test_planted_a_wrong_sign_of_the_bound_is_caught(monkeypatch):
    """Planted: the excess with the box's bounds swapped (value - lower above, upper - value
    below): the figure then hatches where the force is inside the box, and the check fails."""

    def swapped(value, lower, upper):
        with np.errstate(invalid="ignore"):
            return np.maximum(np.maximum(value - lower, upper - value), 0.0)

    monkeypatch.setattr(X, "excess", swapped)
    fig = F.plot_control_input({"ENV": _leaving()})
    with pytest.raises(AssertionError):
        _assert_marks_the_excess(fig)


@pytest.mark.parametrize(
    ("edit", "rule"),
    [({"alpha": 0.8}, "too dark"), ({"zorder": 5}, "drawn over a line")],
)
def test_planted_the_figure_rules_hold_the_hatching_to_the_shading_rules(edit, rule):
    """Planted: a dark hatching, or one over the lines: figrules' shading rule names it."""
    fig = F.plot_control_input({"ENV": _leaving()})
    (coll,) = [c for c in fig.axes[1].collections if c.get_gid() == "limit-excess"]
    coll.set(**edit)
    assert any(rule in p for p in check_figure(fig))


# ---------------------------------------------------------------------------- captions
def _row(label, status="ok", **kw):
    return {"label": label, "status": status, **kw}


def test_the_caption_gives_the_summary_excess():
    runs = {
        "ENV 1 ms": _row("ENV 1 ms", box_excess_time=0.0, box_excess_time_x=math.nan,
                         box_excess_max_x=math.nan, box_excess_time_z=0.0, box_excess_max_z=0.0),
        "ENV 10 ms": _row("ENV 10 ms", "diverged", box_excess_time=0.103,
                          box_excess_time_x=math.nan, box_excess_max_x=math.nan,
                          box_excess_time_z=0.103, box_excess_max_z=3611.56),
    }  # fmt: skip
    words = box_excess_words(runs)
    assert "ENV 10 ms (diverged): z 0.103 s, up to 3612 N" in words
    assert "ENV 1 ms:" not in words and ": x" not in words  # kept it; x has no box
    del runs["ENV 10 ms"]
    assert "kept the box in every run shown" in box_excess_words(runs)
    # no box at all (a motor-torque case): nothing said about a box
    assert box_excess_words({"PID": _row("PID", box_excess_time=math.nan)}) == ""
    assert box_excess_words({"PID": _row("PID")}) == ""  # an old summary without the columns


def test_the_tension_caption_gives_the_worst_cable():
    runs = {
        "ENV": _row("ENV", tension_excess_time=1.703, tension_excess_max_1=0.399,
                    tension_excess_max_2=0.707, slack_time=0.0),
        "TMPC": _row("TMPC", tension_excess_time=0.0, tension_excess_max_1=0.0, slack_time=0.0),
    }  # fmt: skip
    words = tension_excess_words(runs)
    assert "ENV 1.7 s, up to 0.707 N (cable 2)" in words and "TMPC" not in words
    assert "on winches" in words  # a drive run: transients, not what the verdict counts
    runs["ENV"]["slack_time"] = None
    assert "on winches" not in tension_excess_words(runs)
    del runs["ENV"]
    assert tension_excess_words(runs) == ""


# ---------------------------------------------------------------------------- tables
ROWS = [
    # a box case: z boxed, x not; the 10 ms run left the box
    {"id": "a", "label": "ENV", "rig": "two_cable", "case": "box", "status": "ok",
     "max_err_z": 0.09, "box_excess_time_x": math.nan, "box_excess_max_x": math.nan,
     "box_excess_time_z": 0.0, "box_excess_max_z": 0.0, "box_excess_time": 0.0,
     "tension_excess_time": 0.0, "tension_excess_max_1": 0.0},
    {"id": "b", "label": "ENV 10 ms", "rig": "two_cable", "case": "box", "status": "diverged",
     "max_err_z": 0.43, "box_excess_time_x": math.nan, "box_excess_max_x": math.nan,
     "box_excess_time_z": 0.103, "box_excess_max_z": 3611.5, "box_excess_time": 0.103,
     "tension_excess_time": 0.0, "tension_excess_max_1": 0.0},
    # a motor-torque case: no box at all; the tensions passed their cap
    {"id": "c", "label": "ENV", "rig": "two_cable", "case": "torque", "status": "ok",
     "max_err_z": 0.027, "box_excess_time_x": math.nan, "box_excess_max_x": math.nan,
     "box_excess_time_z": math.nan, "box_excess_max_z": math.nan, "box_excess_time": math.nan,
     "tension_excess_time": 0.031, "tension_excess_max_1": 0.465},
]  # fmt: skip


def test_the_results_tables_carry_the_excess_columns():
    tracking, effort = results_tables(ROWS)
    h = tracking.headers
    assert "outside box z (s)" in h and "max over box z (N)" in h
    assert not any("box x" in c for c in h)  # no run bounds x: no column of n/a
    by = {(r[h.index("case")], r[h.index("controller")]): r for r in tracking.rows}
    assert by[("box", "ENV 10 ms")][h.index("max over box z (N)")] == 3611.5
    assert by[("box", "ENV")][h.index("outside box z (s)")] == 0.0  # kept it: a 0
    assert by[("torque", "ENV")][h.index("outside box z (s)")] == "n/a"  # no box: n/a
    e = effort.headers
    assert "F outside bounds (s)" in e and "max F over bounds 1 (N)" in e
    cells = {r[e.index("case")]: r[e.index("max F over bounds 1 (N)")] for r in effort.rows}
    assert cells["torque"] == 0.465
    assert "n/a" in tracking.to_markdown() and "n/a" in tracking.to_latex()


def test_the_per_case_table_says_what_left_which_limit():
    a, b, c = ROWS
    assert left_limits_text(a) == "0"
    assert left_limits_text(b) == "box 0.103 s (max 3612 N)"
    assert left_limits_text(c) == "tensions 0.031 s (max 0.465 N)"
    assert left_limits_text({"box_excess_time": math.nan}) == "n/a"
