"""What the plant received outside its limits (``study.runs.excess``): hand-computed cases and a
two-cable run whose delivered force leaves the box, checked through the rig's own W(p) F."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.base import Command, Controller
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, two_cable
from study import simulate
from study.core.record import Record
from study.runs.excess import EXCESS_TOL, limit_excess_metrics
from study.runs.metrics import run_metrics

DT = 1e-3
BOX = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))  # the paper's two-cable z box


def _record(w, lo, hi, F, flo, fhi) -> Record:
    K = len(w)
    arrays = {
        "t": np.arange(K) * DT,
        "w_applied": np.asarray(w, float),
        "box_lower": np.asarray(lo, float),
        "box_upper": np.asarray(hi, float),
        "tension": np.asarray(F, float),
        "tension_lower": np.asarray(flo, float),
        "tension_upper": np.asarray(fhi, float),
    }
    return Record(arrays, "ok", "", {"dt": DT})


def test_excess_by_hand():
    inf = np.inf
    w = [[5.0, 29.0], [-9.0, 29.5], [0.0, 29.42 + 0.5 * EXCESS_TOL], [1.0, 28.8], [2.0, np.nan]]
    lo, hi = np.tile([-inf, 28.9], (5, 1)), np.tile([inf, 29.42], (5, 1))
    F = [[3.0], [-0.25], [3.0], [7.5], [3.0]]
    flo, fhi = np.zeros((5, 1)), np.full((5, 1), 7.0)
    m = limit_excess_metrics(_record(w, lo, hi, F, flo, fhi), ["x", "z"], DT)
    assert np.isnan(m["box_excess_time_x"]) and np.isnan(m["box_excess_max_x"])  # no box on x
    assert m["box_excess_time_z"] == pytest.approx(2 * DT)  # 29.5 and 28.8; on the bound: in
    assert m["box_excess_max_z"] == pytest.approx(0.1)
    assert m["box_excess_time"] == pytest.approx(2 * DT)
    assert m["tension_excess_time_1"] == pytest.approx(2 * DT)  # -0.25 below 0, 7.5 above 7
    assert m["tension_excess_max_1"] == pytest.approx(0.5)
    assert m["tension_excess_time"] == pytest.approx(2 * DT)


def test_no_limit_at_all_reads_not_applicable():
    inf = np.inf
    rec = _record(np.ones((3, 1)), np.full((3, 1), -inf), np.full((3, 1), inf), np.ones((3, 1)),
                  np.full((3, 1), -inf), np.full((3, 1), inf))  # fmt: skip
    m = limit_excess_metrics(rec, ["z"], DT)
    assert all(np.isnan(v) for v in m.values()), m


class Shove(Controller):
    """Commands +-500 N sideways and a z force inside the box: a two-cable rig cannot pull
    sideways without pulling up, so the delivered z leaves the box."""

    name = "shove"

    def reset(self, ctx):
        self.k = 0

    def step(self, obs):
        self.k += 1
        return Command(np.array([500.0 * (-1) ** self.k, 29.2]))


def test_a_command_the_cables_cannot_realise_inside_the_box_is_seen():
    rig = two_cable()
    rec = simulate(rig, BOX, Shove(), Constant([0.0, 0.7]), 0.05)
    m = run_metrics(rec)
    # independently: what the cables delivered, W(p) F, at each recorded pose
    w = np.array([rig.wrench_matrix(p) @ f for p, f in zip(rec.x, rec.tension, strict=True)])
    over = np.maximum(w[:, 1] - 29.42, 28.9 - w[:, 1])
    assert over.min() > 100.0  # every step far out of the box
    assert m["box_excess_max_z"] == pytest.approx(over.max(), rel=1e-9)
    assert m["box_excess_time_z"] == pytest.approx(rec.t.size * DT)
    assert np.isnan(m["box_excess_time_x"])
    assert m["tension_excess_time"] == 0.0  # the tensions kept their bounds


def test_a_controller_inside_the_box_delivers_inside_it():
    rec = simulate(two_cable(), BOX, ComputedTorquePD(), Constant([0.0, 0.7]), 0.3)
    m = run_metrics(rec)
    assert m["box_excess_time_z"] == 0.0 and m["box_excess_max_z"] < EXCESS_TOL
    assert m["box_excess_time"] == 0.0 and m["tension_excess_time"] == 0.0
