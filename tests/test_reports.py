"""Reports: figure functions on synthetic records, tables against their summary, the PDF."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from scenarios import two_cable_step  # noqa: E402

from controllers.pd import ComputedTorquePD  # noqa: E402
from plants import Limits  # noqa: E402
from plants.limits import BoxLimit, TensionLimit  # noqa: E402
from plants.presets import one_cable, two_cable  # noqa: E402
from plants.references import Quintic, Sinusoid, Stack  # noqa: E402
from reports import figures as F  # noqa: E402
from reports import make_report  # noqa: E402
from reports.style import Palette  # noqa: E402
from reports.summary import summarise  # noqa: E402
from reports.tables import (  # noqa: E402
    Table,
    _parse_metric,
    classify_columns,
    paper_table,
    read_summary,
    results_tables,
)
from study import simulate  # noqa: E402
from study.core.record import Record  # noqa: E402

DT = 0.01
DRUM, RATED = 0.03, 1.01
ANCHORS = [[-0.5435, 1.2199], [0.5435, 1.2199]]


# ---------------------------------------------------------------------------- synthetic data
def synthetic(
    label="envelope", *, envelope=True, K=300, err=0.02, active=(1.0, 1.5), drum=DRUM, seed=0
) -> Record:
    """A two-DOF, two-cable record with known numbers: error ``err`` on z, the z limit binding
    over ``active`` (s), tension cap 25 N, z box [28.9, 29.42] N, x unboxed."""
    rng = np.random.default_rng(seed)
    t = np.arange(K) * DT
    xd = np.column_stack((0.1 * np.sin(t), 0.78 + 0.01 * t))
    e = np.column_stack((np.zeros(K), err * np.exp(-((t - 1.5) ** 2))))
    la = np.zeros((K, 2), bool)
    la[(t >= active[0]) & (t < active[1]), 1] = True
    nan = np.full((K, 2), np.nan)
    A = {
        "t": t,
        "x": xd + e,
        "xdot": np.zeros((K, 2)),
        "xd": xd,
        "xd_dot": np.zeros((K, 2)),
        "xd_ddot": np.zeros((K, 2)),
        "w_cmd": np.column_stack((np.zeros(K), 29.4 + 0.5 * la[:, 1])),
        "w_applied": np.column_stack((np.zeros(K), np.full(K, 29.4))),
        "tension": np.column_stack((20 + t, 22 - t)),
        "tension_lower": np.ones((K, 2)),
        "tension_upper": np.full((K, 2), 25.0),
        "box_lower": np.column_stack((np.full(K, -np.inf), np.full(K, 28.9))),
        "box_upper": np.column_stack((np.full(K, np.inf), np.full(K, 29.42))),
        "limit_active": la,
        "unreachable": np.zeros(K, bool),
        "env_lower": np.full((K, 2), -0.05) if envelope else nan,
        "env_upper": np.full((K, 2), 0.04) if envelope else nan,
        "t_ctrl": t.copy(),
        "solve_time": rng.uniform(1e-5, 1e-3, K),
        "solver_time": np.full(K, np.nan),
        "ctrl_status": np.full(K, "ok", dtype="<U24"),
    }
    meta = {
        "label": label,
        "dt": DT,
        "rig": {
            "name": "two_cable",
            "anchors": ANCHORS,
            "dof_names": ["x", "z"],
            "frame_lower": [-0.5435, 0.0],
            "frame_upper": [0.5435, 1.2199],
            "mass": 3.0,
            "gravity": 9.8,
        },
        "limits": {"box": None, "tension": {"drum_radius": drum, "rated_torque": RATED}},
    }
    return Record(A, "ok", "", meta)


def _gids(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


def _labelled_lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


# ---------------------------------------------------------------------------- figures
def test_trajectory_lines_band_and_shading():
    env, mpc = synthetic("envelope"), synthetic("mpc", envelope=False, active=(0.5, 2.0))
    pal = Palette()
    fig = F.plot_trajectory({"envelope": env, "mpc": mpc}, palette=pal)
    axes = fig.axes
    assert len(axes) == 2  # one per DOF
    for d, ax in enumerate(axes):
        lines = _labelled_lines(ax)
        assert {"target", "envelope", "mpc"} <= set(lines)
        assert lines["envelope"].get_color() == pal("envelope") != pal("mpc")
        np.testing.assert_allclose(lines["mpc"].get_ydata(), mpc.x[:, d])
        bands = _gids(ax, "envelope")  # only the envelope record has one
        assert len(bands) == 1 and isinstance(bands[0], PolyCollection)
        verts = bands[0].get_paths()[0].vertices
        assert verts[:, 1].min() == pytest.approx((env.xd[:, d] - 0.05).min())
        assert verts[:, 1].max() == pytest.approx((env.xd[:, d] + 0.04).max())
    # The limit binds only on z: a strip per record there, nothing on x.
    assert not _gids(axes[0], "limit-active")
    strips = _gids(axes[1], "limit-active")
    assert len(strips) == 2
    xs = sorted(tuple(np.round(p.vertices[:, 0].min(), 6) for p in s.get_paths()) for s in strips)
    assert xs == [(0.5,), (1.0,)]


def test_single_record_trajectory_shades_full_height():
    fig = F.plot_trajectory(synthetic("pd", envelope=False))
    (shade,) = _gids(fig.axes[1], "limit-active")
    ys = shade.get_paths()[0].vertices[:, 1]
    assert ys.min() == 0.0 and ys.max() == 1.0  # axes coordinates: the whole height
    assert not _gids(fig.axes[1], "envelope")


def test_limit_intervals_merge_short_gaps():
    t = np.arange(1000) * 0.001
    mask = np.zeros(1000, bool)
    mask[100:200] = True
    mask[201:300] = True  # a 1 ms gap: closed (default min gap 2 ms)
    mask[600:700] = True
    iv = F.limit_intervals(t, mask)
    assert iv == [pytest.approx((0.1, 0.2)), pytest.approx((0.6, 0.1))]
    assert len(F.limit_intervals(t, mask, min_gap=0.0)) == 3
    assert F.limit_intervals(t, np.zeros(1000, bool)) == []


def test_tensions_lines_per_controller_and_limits():
    a, b = synthetic("envelope"), synthetic("mpc")
    fig = F.plot_tensions([a, b])
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 2
    for j, ax in enumerate(axes):
        lines = _labelled_lines(ax)
        np.testing.assert_allclose(lines["envelope"].get_ydata(), a.tension[:, j])
        limits = _gids(ax, "limit")
        # Cap 25 N and lower bound 1 N, drawn once though both runs share them.
        assert sorted(float(np.nanmax(ln.get_ydata())) for ln in limits) == [1.0, 25.0]


def test_torque_index_from_drum_radius():
    rec = synthetic()
    fig = F.plot_torque_index(rec)
    ax0 = fig.axes[0]
    line = _labelled_lines(ax0)["envelope"]
    np.testing.assert_allclose(line.get_ydata(), 100 * rec.tension[:, 0] * DRUM / RATED)
    (lim,) = _gids(ax0, "limit")
    assert np.nanmax(lim.get_ydata()) == pytest.approx(100 * 25 * DRUM / RATED)
    with pytest.raises(ValueError, match="torque limit"):
        F.plot_torque_index(synthetic(drum=None))


def test_control_input_draws_finite_box_only():
    fig = F.plot_control_input(synthetic("pd"))
    ax_x, ax_z = fig.axes
    assert not _gids(ax_x, "limit")  # x unboxed (+-inf)
    lims = sorted(float(ln.get_ydata()[0]) for ln in _gids(ax_z, "limit"))
    assert lims == [28.9, 29.42]
    assert "pd commanded" in _labelled_lines(ax_z)


def test_error_figure_marks_recovery_per_dof():
    rec = synthetic("envelope")
    fig = F.plot_error(rec, marks={"envelope": [np.nan, 2.25]})
    ax_x, ax_z = fig.axes
    assert not _gids(ax_x, "recovery")
    (mark,) = _gids(ax_z, "recovery")
    assert mark.get_xdata()[0] == pytest.approx(2.25)
    np.testing.assert_allclose(_labelled_lines(ax_z)["envelope"].get_ydata(), 1e3 * rec.error[:, 1])


def test_settle_instants_brute_force_and_metrics():
    rec = synthetic(err=0.05, active=(1.0, 1.5))
    band = 0.01
    inst = F.settle_instants(rec, band)
    assert inst[0] == 0.0  # x error is zero: it never left the band, nothing to mark
    # Brute force on z: the end of the last sample with |e| > band.
    t, e = rec.t, np.abs(rec.error[:, 1])
    k = max(k for k in range(len(t)) if e[k] > band)
    assert inst[1] == pytest.approx(t[k] + (t[1] - t[0]))
    metrics = pytest.importorskip("study.runs.metrics")
    m = metrics.run_metrics(rec, band)
    assert m["settle_z"] == pytest.approx(inst[1], abs=1e-9)
    assert m["recovery_z"] == pytest.approx(inst[1] - 1.5, abs=1e-9)  # after the release
    assert m["recovery_x"] == 0.0 and m["settle_x"] == 0.0  # the figure's "in band throughout"
    assert F.recovery_instants is F.settle_instants  # one return time for all


def test_comparison_same_axes():
    recs = {"envelope": synthetic("envelope"), "mpc": synthetic("mpc", envelope=False)}
    fig = F.plot_comparison(recs, marks={"envelope": 2.0, "mpc": 2.5})
    assert len(fig.axes) == 4  # DOF x (trajectory, error)
    traj_z, err_z = fig.axes[2], fig.axes[3]
    assert {"envelope", "mpc", "target"} <= set(_labelled_lines(traj_z))
    assert len(_gids(traj_z, "envelope")) == 1
    assert sorted(ln.get_xdata()[0] for ln in _gids(err_z, "recovery")) == [2.0, 2.5]


def test_comparison_marks_recovery_only_where_the_error_left_the_band():
    """x never leaves the band (zero error), mpc's z stays inside it (5 mm < 10 mm): neither
    gets a recovery mark; envelope's z, 50 mm out when the limit lets go at 1.5 s, gets one
    where its error is back inside."""
    band = 0.01
    recs = {"envelope": synthetic("envelope", err=0.05), "mpc": synthetic("mpc", err=0.005)}
    palette = Palette()
    marks = {lab: F.recovery_instants(r, band) for lab, r in recs.items()}
    fig = F.plot_comparison(recs, marks=marks, palette=palette)
    err_x, err_z = fig.axes[1], fig.axes[3]
    assert not _gids(err_x, "recovery")
    (mark,) = _gids(err_z, "recovery")
    assert mark.get_color() == palette("envelope")
    t_mark = mark.get_xdata()[0]
    rec = recs["envelope"]
    k = int(np.argmin(np.abs(rec.t - t_mark)))
    assert abs(rec.error[k, 1]) <= band < abs(rec.error[k - 1, 1]) and t_mark > 1.5


def test_sweep_one_line_per_controller_sorted():
    rows = [
        {"label": "envelope", "kp": 3.0, "m": 1.0},
        {"label": "envelope", "kp": 1.0, "m": 3.0},
        {"label": "mpc", "kp": 2.0, "m": 5.0},
        {"label": "mpc", "kp": 1.0, "m": math.nan},
    ]
    fig = F.plot_sweep(rows, "kp", "m")
    lines = _labelled_lines(fig.axes[0])
    assert set(lines) == {"envelope", "mpc"}
    np.testing.assert_allclose(lines["envelope"].get_xdata(), [1.0, 3.0])
    np.testing.assert_allclose(lines["envelope"].get_ydata(), [3.0, 1.0])
    np.testing.assert_allclose(lines["mpc"].get_xdata(), [2.0])  # NaN point dropped


def test_solve_times_cdf_per_controller():
    st = {"envelope": np.array([1e-4, 2e-4, 3e-4]), "mpc": np.array([1e-3, 4e-3])}
    fig = F.plot_solve_times(st)
    ax = fig.axes[0]
    lines = _labelled_lines(ax)
    assert {"envelope", "mpc"} <= set(lines)
    np.testing.assert_allclose(lines["envelope"].get_xdata(), [0.1, 0.2, 0.3])  # ms
    medians = sorted(ln.get_xdata()[0] for ln in ax.get_lines() if ln.get_marker() == "o")
    assert medians == pytest.approx([0.2, 2.5])
    assert ax.get_xscale() == "log"


def test_step_times_of_the_compiled_law_are_drawn_as_a_mean_not_a_distribution():
    """The compiled law's record holds each step's equal share of the kernel's wall time: the
    figure draws it as one dashed line at that mean, says so in the legend, and marks no
    median; a controller timed step by step keeps its distribution."""
    env, pd = synthetic("envelope"), synthetic("pd", seed=1)
    share = 2.5e-5  # s, the same for every step, as the compiled loop writes it
    env.arrays["solve_time"] = np.full(env.t_ctrl.size, share)  # the record's step times
    env.meta["loop"] = {"path": "compiled", "controller": "compiled"}
    pd.meta["loop"] = {"path": "compiled", "controller": "python"}
    assert F.timed_per_step(env) is False and F.timed_per_step(pd) is True
    fig = F.plot_solve_times({"envelope": env, "pd": pd})
    ax = fig.axes[0]
    (flat,) = _gids(ax, "untimed")
    assert flat.get_label() == "envelope" and flat.get_linestyle() == "--"
    np.testing.assert_allclose(flat.get_xdata(), [1e3 * share] * 2)  # ms, one x: no spread
    np.testing.assert_allclose(flat.get_ydata(), [0.0, 100.0])
    ms = np.sort(1e3 * pd.solve_time)
    np.testing.assert_allclose(_labelled_lines(ax)["pd"].get_xdata(), ms)  # still a CDF
    medians = [ln.get_xdata()[0] for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert medians == pytest.approx([np.median(ms)])  # pd's only
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert F.COMPILED_STEP_NOTE in legend and "median" in legend
    # A record that does not say which loop ran it is drawn as before.
    del env.meta["loop"]
    assert F.timed_per_step(env) is None
    fig = F.plot_solve_times({"envelope": env})
    assert not _gids(fig.axes[0], "untimed")


def test_results_table_says_p95_is_not_available_for_an_untimed_run():
    rows = [
        {"id": "a", "label": "ENV", "rig": "two_cable", "status": "ok"},
        {"id": "b", "label": "PD", "rig": "two_cable", "status": "ok"},
    ]
    for r, (med, p95) in zip(rows, ((2.5e-5, 2.5e-5), (2e-5, 6e-5)), strict=True):
        r.update(solve_median=med, solve_p95=p95, tension_max_1=20.0)
    (effort,) = [t for t in results_tables(rows, untimed={"a"}) if "step" in t.title]
    col = effort.headers.index("p95 step (ms)")
    med = effort.headers.index("median step (ms)")
    by = {row[1]: row for row in effort.rows}
    assert by["ENV"][col] == "n/a (not timed per step)"
    assert by["ENV"][med] == pytest.approx(2.5e-2)  # the mean per step, in ms
    assert by["PD"][col] == pytest.approx(6e-2)
    assert any("not timed step by step" in n for n in effort.notes)
    assert "n/a (not timed per step)" in effort.to_latex("tab:x")
    (plain,) = [t for t in results_tables(rows) if "step" in t.title]
    assert plain.rows[0][col] == pytest.approx(2.5e-2) and not plain.notes


def test_rig_drawing():
    rec = synthetic("pd")
    fig = F.plot_rig(rec, snapshots=3)
    ax = fig.axes[0]
    (anchors,) = _gids(ax, "anchor")
    np.testing.assert_allclose(anchors.get_offsets(), ANCHORS)
    (path,) = _gids(ax, "path")
    np.testing.assert_allclose(path.get_xydata(), rec.x)
    assert len(_gids(ax, "cable")) == 3 * 2
    assert ax.get_xlabel() == "$x$ (m)"


def test_animation_small_gif(tmp_path):
    from matplotlib.animation import PillowWriter
    from PIL import Image

    anim = F.animate_run(synthetic(), frames=4)
    path = tmp_path / "a.gif"
    anim.save(path, writer=PillowWriter(fps=4), dpi=40)
    assert Image.open(path).n_frames == 4


def test_palette_stable_and_distinct():
    pal = Palette()
    a, b, c, d = pal("envelope"), pal("mpc-N20"), pal("mpc-N5"), pal("envelope")
    assert a == d and len({a, b, c}) == 3


# ---------------------------------------------------------------------------- tables
@pytest.mark.parametrize(
    "name, kind, comp, scale",
    [
        ("max_err_z", "max_error", "z", 1.0),
        ("max_abs_error_x_m", "max_error", "x", 1.0),
        ("rms_err_x", "rms_error", "x", 1.0),
        ("recovery_z", "recovery", "z", 1.0),
        ("t_recovery_ms", "recovery", "", 1e-3),
        ("limit_time_z", "time_at_limit", "z", 1.0),
        ("env_violations", "envelope_violations", "", 1.0),
        ("tension_max_2", "max_tension", "2", 1.0),
        ("max_tension_c3", "max_tension", "3", 1.0),
        ("solve_median", "solve_median", "", 1.0),
        ("solve_time_p95_us", "solve_p95", "", 1e-6),
        ("tension_rate_max", None, None, None),
        ("tension_mean_1", None, None, None),
        ("iae_x", None, None, None),
        ("wall_time", None, None, None),
    ],
)
def test_metric_names_recognised(name, kind, comp, scale):
    col = _parse_metric(name, ("x", "z"))
    if kind is None:
        assert col is None
    else:
        assert (col.kind, col.component, col.scale) == (kind, comp, scale)


def _rows():
    """Two runs' summary rows (an envelope and an MPC on the two-cable rig), in m, s, N."""
    common = {"case": "", "rig": "two_cable", "seed": 0, "status": "ok", "message": ""}
    common |= {"kp": 1.0, "wall_time": 0.1}
    metrics = ("max_err_x", "max_err_z", "recovery_x", "recovery_z", "tension_max_1")
    metrics += ("solve_median", "solve_p95", "effort")
    return [
        {"id": "a1", "label": "envelope", "controller": "envelope", **common,
         **dict(zip(metrics, (0.01, 0.02, 0.1, 0.2, 24.0, 2e-5, 5e-5, 7.0), strict=True))},
        {"id": "b1", "label": "mpc", "controller": "mpc_linear", **common,
         **dict(zip(metrics, (0.03, 0.06, 0.3, 0.5, 26.0, 2e-3, 4e-3, 9.0), strict=True))},
    ]  # fmt: skip


def test_classify_runner_layout():
    roles = classify_columns(_rows())
    assert (roles["id"], roles["label"], roles["rig"], roles["status"]) == (
        "id",
        "label",
        "rig",
        "status",
    )
    assert roles["params"] == ["kp"]  # between message and wall_time
    assert [c.name for c in roles["metrics"]] == [
        "max_err_x",
        "max_err_z",
        "recovery_x",
        "recovery_z",
        "tension_max_1",
        "solve_median",
        "solve_p95",
    ]


def test_table_formats():
    tab = Table(
        "Results a_b",
        ["rig", "max |e| z (m)", "n"],
        [["two_cable", 0.0123456, 3], ["one_cable", math.nan, None]],
    )
    md = tab.to_markdown()
    assert "| two_cable | 0.01235 | 3 |" in md and r"max \|e\| z (m)" in md
    assert "| one_cable | – | – |" in md
    tex = tab.to_latex("tab:x")
    for rule in (r"\toprule", r"\midrule", r"\bottomrule", r"\label{tab:x}"):
        assert rule in tex
    assert r"two\_cable" in tex and r"Results a\_b" in tex and "{lrr}" in tex
    rows = list(csv.reader(tab.to_csv().splitlines()))
    assert rows[1] == ["two_cable", "0.0123456", "3"] and rows[2] == ["one_cable", "", ""]


def test_summarise_says_who_and_by_how_much():
    text = " ".join(summarise(_rows()))
    assert "envelope had the lower max error (0.02 m vs 0.06 m for mpc, 3x lower)" in text
    # Recovery is the worst DOF's: 0.2 s against 0.5 s.
    assert "envelope recovered faster (0.2 s vs 0.5 s for mpc, 0.3 s sooner)" in text
    assert text.count("holds in 1 of 1") == 2  # both Sec. IV-B claims
    rows = _rows()
    rows[0]["recovery_z"] = math.nan  # z never came back within the band: not recovered
    rows[1]["max_err_z"], rows[1]["max_err_x"] = 0.015, 0.01
    text = " ".join(summarise(rows))
    assert "mpc recovered in 0.5 s while envelope did not come back" in text
    assert "mpc had the lower max error (0.015 m vs 0.02 m for envelope, 25% lower)" in text
    assert "holds in 0 of 1" in text


def test_paper_table_labels_and_values():
    tab = paper_table(_rows())
    z = [r for r in tab.rows if r[1] == "max |e| z (m)"]
    assert z and z[0][3] == "paper (exp)" and z[0][4] == 0.097
    # an experiment's number is not set beside an ideal simulation
    assert z[0][5] is None and z[0][7].startswith("not comparable: the paper's experiment")
    assert all(r[0] == "two_cable" for r in tab.rows)  # rigs not in the study left out
    assert all(not (r[7] or "").startswith("mpc") for r in tab.rows)
    # a printed value with no comparable run of ours says why
    assert all(r[5] is not None or r[7].startswith(("not comparable", "no run")) for r in tab.rows)


def test_paper_table_sets_a_printed_simulation_value_beside_its_own_scenario_only():
    one = {**_rows()[0], "rig": "one_cable", "max_err": None, "tension_max_1": 5.69}
    rows = [
        {**one, "id": "n", "case": "one_nolimit", "max_err_z": 4.5e-4},
        {**one, "id": "l2", "case": "one_limit2", "max_err_z": 0.886},
        {**one, "id": "t", "case": "tutorial_lift", "max_err_z": 0.39},
    ]
    tab = paper_table(rows)
    lim2 = [r for r in tab.rows if r[2] == "Limit 2"]
    # ours and ours - paper by hand, from the run whose case names "Limit 2" only
    assert [(r[5], r[7]) for r in lim2] == [(0.886, lim2[0][7])] and "one_limit2" in lim2[0][7]
    assert lim2[0][6] == pytest.approx(0.886 - 0.89)
    sim = [r for r in tab.rows if r[2] == "no limit" and r[3] == "paper (sim)" and "e|" in r[1]]
    assert [r[5] for r in sim] == [4.5e-4]
    # with no case naming the scenario, the line says why instead of pairing by "limited"
    tab = paper_table([rows[2]])
    lim2 = [r for r in tab.rows if r[2] == "Limit 2"]
    assert lim2[0][5] is None and "no case of this study" in lim2[0][7]


# ---------------------------------------------------------------------------- the report
def _metrics(rec: Record) -> dict:
    """Independent metrics, with the runner's column names."""
    names = rec.meta["rig"]["dof_names"]
    e = rec.error
    dt = rec.meta["dt"]
    out = {}
    for i, d in enumerate(names):
        out[f"max_err_{d}"] = float(np.abs(e[:, i]).max())
        out[f"rms_err_{d}"] = float(np.sqrt((e[:, i] ** 2).mean()))
        out[f"limit_time_{d}"] = float(rec.limit_active[:, i].sum() * dt)
    for j in range(rec.tension.shape[1]):
        out[f"tension_max_{j + 1}"] = float(rec.tension[:, j].max())
    out["solve_median"] = float(np.median(rec.solve_time))
    out["solve_p95"] = float(np.percentile(rec.solve_time, 95))
    return out


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory) -> Path:
    """A results folder from real short runs: PD under a binding z box on the two-cable rig
    (two gains x two box caps) and PD under a torque-derived tension cap on the one-cable rig."""
    out = tmp_path_factory.mktemp("study")
    ref2 = Stack((Sinusoid(0.0, 0.05, 0.5), Quintic(0.78, 0.83, 0.2, 1.0)))
    runs = []
    for cap in (29.42, 29.6):
        for label, kp in (("pd-soft", 100.0), ("pd-stiff", 900.0)):
            lim = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, cap]))
            ctrl = ComputedTorquePD(kp=kp, kd=2 * math.sqrt(kp))
            rec = simulate(two_cable(), lim, ctrl, ref2, 1.5, 1e-3, meta={"label": label})
            runs.append((f"tc{cap}{label}", label, "two_cable", {"cap": cap}, rec))
    rig1 = one_cable()
    tl = TensionLimit.from_torque([0.10 * 1.01], drum_radius=0.02, lower=0.5, n_cables=1)
    rec = simulate(
        rig1,
        Limits(tension=tl),
        ComputedTorquePD(kp=400.0, kd=40.0),
        Quintic([1.0], [1.2], 0.2, 0.8),
        1.5,
        1e-3,
        meta={"label": "pd-soft"},
    )
    runs.append(("oc", "pd-soft", "one_cable", {"cap": 29.42}, rec))
    rows = []
    for rid, label, rig, params, rec in runs:
        rec.save(out / "runs" / f"{rid}.npz")
        rows.append(
            {
                "id": rid,
                "label": label,
                "controller": "pd",
                "case": "",
                "rig": rig,
                "seed": 0,
                "status": rec.status,
                "message": rec.message,
                **params,
                "wall_time": 0.1,
                **_metrics(rec),
            }
        )
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, cols)
        w.writeheader()
        w.writerows(
            [{k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows]
        )
    (out / "config.resolved.yaml").write_text(
        "name: test_study\ndescription: PD under box and torque limits\n"
        "scenario: {rig: two_cable, duration: 1.5}\nmetrics: {band: 0.01}\n"
    )
    (out / "manifest.json").write_text(json.dumps({"study": "test_study"}))
    return out


def _pdf_pages(path: Path) -> int:
    return len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", path.read_bytes()))


@pytest.fixture(scope="module")
def report_pdf(results_dir) -> Path:
    return make_report(results_dir, jobs=1)


def test_make_report(results_dir, report_pdf):
    pdf = report_pdf
    rep = results_dir / "report"
    assert pdf == rep / "report.pdf" and pdf.is_file()
    contents = json.loads((rep / "contents.json").read_text())
    kinds = [c["kind"] for c in contents]
    assert kinds[0] == "section" and contents[0]["name"] == "verdict"
    figs = [c["name"] for c in contents if c["kind"] == "figure"]
    for want in (
        "glance_two_cable_cap_29_42",
        "glance_two_cable_cap_29_6",
        "compare_two_cable_cap_29_42",
        "tensions_two_cable_cap_29_6",
        "control_input_two_cable_cap_29_42",
        "rigs",  # two rigs: one figure, a panel each
        "compare_one_cable_cap_29_42",
        "solve_times",
    ):
        assert want in figs, want
    index = (rep / "index.md").read_text()
    for name in figs:
        assert (rep / "figures" / f"{name}.svg").stat().st_size > 0
        assert f"(figures/{name}.svg)" in index
    for slug in ("tracking", "effort", "paper"):
        for ext in ("md", "csv", "tex"):
            assert (rep / "tables" / f"{slug}.{ext}").is_file()
    assert "stiff" in index and "## Verdict" in index
    # no temporary files left behind by the atomic writes
    assert not list(rep.rglob("*.tmp"))


def test_tables_hold_the_summary_numbers(results_dir, report_pdf):
    summary = read_summary(results_dir / "summary.csv")
    with open(results_dir / "report" / "tables" / "tracking.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(summary)
    for want in summary:
        got = next(
            r
            for r in table
            if r["rig"] == want["rig"]
            and r["controller"] == want["label"]
            and float(r["cap"]) == want["cap"]
        )
        assert float(got["max |e| z (m)"]) == want["max_err_z"]
        assert float(got["RMS e z (m)"]) == want["rms_err_z"]
        assert float(got["at limit z (s)"]) == want["limit_time_z"]
    with open(results_dir / "report" / "tables" / "effort.csv", newline="") as fh:
        effort = list(csv.DictReader(fh))
    for want, got in zip(
        sorted(summary, key=lambda r: (r["rig"], r["label"], r["cap"])), effort, strict=True
    ):
        assert float(got["max F 1 (N)"]) == want["tension_max_1"]
        assert float(got["median step (ms)"]) == pytest.approx(1e3 * want["solve_median"])
    md = (results_dir / "report" / "tables" / "tracking.md").read_text()
    assert f"{summary[0]['max_err_z']:.4g}" in md


def test_report_with_gif(results_dir, tmp_path, monkeypatch):
    from reports import report

    monkeypatch.setattr(report, "GIF_FRAMES", 3)
    # One panel only, to keep it quick: the one-cable run.
    small = tmp_path / "one"
    (small / "runs").mkdir(parents=True)
    rows = [r for r in read_summary(results_dir / "summary.csv") if r["rig"] == "one_cable"]
    (small / "runs" / "oc.npz").write_bytes((results_dir / "runs" / "oc.npz").read_bytes())
    with open(small / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    pdf = report.make_report(small, gif=True, jobs=1)
    (gif_path,) = (small / "report").glob("anim_one_cable*.gif")
    assert gif_path.name in (small / "report" / "index.md").read_text()
    assert pdf.is_file()


def test_report_errors(tmp_path):
    from reports.report import ReportError

    with pytest.raises(ReportError, match="summary.csv"):
        make_report(tmp_path)


@pytest.mark.parametrize(
    "name, text, what",
    [
        ("manifest.json", '{"study": "cut', "manifest is not valid JSON"),
        ("manifest.json", "[1, 2]", "manifest must be a JSON object"),
        ("config.resolved.yaml", "name: [cut\n", "resolved study is not valid YAML"),
        ("config.resolved.yaml", "- a\n- b\n", "resolved study must be a mapping"),
        ("manifest.json", "\0\0binary", "binary data"),
    ],
)
def test_report_names_a_broken_optional_file(tmp_path, name, text, what):
    """A manifest or resolved study that is there but cut short, edited by hand or replaced is
    one error line naming the file (the results-folder readers), not a traceback or a silent
    empty mapping; a missing one is fine (both are optional)."""
    from reports.report import ReportError

    (tmp_path / "summary.csv").write_text("id,label,status\nr0,pd,ok\n")
    (tmp_path / name).write_text(text)
    with pytest.raises(ReportError) as info:
        make_report(tmp_path, jobs=1)
    msg = str(info.value)
    assert name in msg and what in msg and "\n" not in msg


def _tiny_study(tmp_path, name="tiny", grid=None, claims=None, label="pd-soft"):
    studyconfig = pytest.importorskip("study.schemas.study")
    runner = pytest.importorskip("study.runs.runner")
    doc = {
        "name": name,
        "description": "two PDs under the printed box",
        "scenario": two_cable_step(0.82, 0.1, 0.6, 1.0, position=[0.0], dt=0.001),
        "controllers": [
            {"name": "pd", "label": label, "params": {"kp": 100.0, "kd": 20.0}},
            {"name": "pd", "label": "pd-stiff", "params": {"kp": 900.0, "kd": 60.0}},
        ],
    }
    if grid:
        doc["sweep"] = {"grid": grid}
    if claims:
        doc["claims"] = claims
    resolved = studyconfig.load_study(doc)
    runner.run_study(resolved, tmp_path / name, jobs=1, progress=False)
    return tmp_path / name


def test_report_from_the_study_runner(tmp_path):
    """End to end: a real (tiny) study through study.runs.runner, then the report."""
    out = _tiny_study(tmp_path)
    make_report(out, jobs=1)
    contents = json.loads((out / "report" / "contents.json").read_text())
    assert "compare_two_cable" in [c["name"] for c in contents]
    summary = read_summary(out / "summary.csv")
    md = (out / "report" / "tables" / "tracking.md").read_text()
    for r in summary:
        assert f"{r['max_err_z']:.4g}" in md


def test_report_pdf_outline_captions_and_verdict_read_back(tmp_path):
    """The typeset PDF, read back with pypdf: one page size, an outline of the sections,
    numbered captions, the verdict table's cells; user text with markup characters intact."""
    pypdf = pytest.importorskip("pypdf")
    weird = "pd $soft$ #x *y* ]{"  # Typst/TeX-like text in a label must print as written
    claims = [
        {
            "name": "stiff is better",
            "text": "the stiff PD deviates less than [soft] #1",
            "metric": "max_err_z",
            "subject": "pd-stiff",
            "against": [weird],
        }
    ]
    out = _tiny_study(tmp_path, claims=claims, label=weird)
    pdf = make_report(out, jobs=1)
    reader = pypdf.PdfReader(str(pdf))
    sizes = {
        (round(float(p.mediabox.width)), round(float(p.mediabox.height))) for p in reader.pages
    }
    assert len(sizes) == 1
    outline = [o.title for o in reader.outline if not isinstance(o, list)]
    for want in ("1 Verdict", "2 Setup", "3 Results at a glance", "4 Paper-style figures"):
        assert want in outline, outline
    assert any(t.startswith("A ") for t in outline)
    text = "\n".join(p.extract_text() for p in reader.pages)
    flat = re.sub(r"\s+", " ", text)
    # Page 1 has the verdict per case (Table 1); every comparison is in the appendix.
    assert "Table 1: Verdict per case" in flat
    assert "Verdict of the study's claims, every comparison." in flat
    assert "Figure 1:" in flat and "Figure 2:" in flat
    assert "the stiff PD deviates less than [soft] #1" in flat
    rows = read_summary(out / "summary.csv")
    e = {r["label"]: r["max_err_z"] for r in rows}
    holds = e["pd-stiff"] < e[weird]
    assert ("1 of 1" if holds else "0 of 1") in flat
    assert weird.replace(" ", "") in flat.replace(" ", "")


def test_grid_over_a_list_valued_key_draws_every_value(tmp_path):
    """A sweep.grid over limits.box.upper (list values): a panel, and figures, per value."""
    grid = {"limits.box.upper": [[None, 29.42], [None, 29.6]]}
    out = _tiny_study(tmp_path, name="grid", grid=grid)
    make_report(out, jobs=1)
    contents = json.loads((out / "report" / "contents.json").read_text())
    figs = [c["name"] for c in contents if c["kind"] == "figure"]
    for v in ("29_42", "29_6"):
        assert f"glance_two_cable_upper_null_{v}" in figs, figs
        assert f"compare_two_cable_upper_null_{v}" in figs, figs
    # ... and the headroom map over the two values, its columns at 0.02 and 0.2 N
    assert "headroom_two_cable" in figs


def test_report_is_atomic_when_killed(tmp_path, monkeypatch):
    """A report that dies while writing report.pdf leaves the previous report.pdf whole."""
    from study.core import resultsio  # the one atomic write, which reports use too

    out = _tiny_study(tmp_path)
    pdf = make_report(out, jobs=1)
    before = pdf.read_bytes()
    real = resultsio.os.replace

    def die(src, dst):
        if str(dst).endswith("report.pdf"):
            raise KeyboardInterrupt  # as a kill would, after the temp file was written
        return real(src, dst)

    monkeypatch.setattr(resultsio.os, "replace", die)
    with pytest.raises(KeyboardInterrupt):
        make_report(out, jobs=1)
    assert pdf.read_bytes() == before
    assert not list((out / "report").glob(".report.pdf.*"))


# ---------------------------------------------------------------------------- many labels, zip
def test_label_groups_cover_every_label_once():
    from reports.report import label_groups

    labels = [f"L{i}" for i in range(9)]
    groups = label_groups(labels, 6, first="L0")
    assert all(g[0] == "L0" and len(g) <= 6 for g in groups)
    rest = [lab for g in groups for lab in g[1:]]
    assert sorted(rest) == sorted(labels[1:]) and len(rest) == len(set(rest))
    assert label_groups(labels[:4], 6) == [labels[:4]]


def test_palette_distinct_for_many_labels():
    pal = Palette()
    colors = [pal(f"ctrl-{i}") for i in range(17)]
    assert len(set(colors)) == 17


def _write_summary(path: Path, rows: list[dict]) -> None:
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, cols)
        w.writeheader()
        w.writerows(
            [{k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows]
        )


@pytest.fixture(scope="module")
def many_dir(tmp_path_factory) -> Path:
    """A synthetic study: 9 labels on one rig; the MPC label alone sweeps (q_pos, q_vel) in
    lock-step over 3 values ("MPC:controller.params.q_pos" columns, as the runner names
    them), its max error set to 0.01 * log10(q_pos)."""
    out = tmp_path_factory.mktemp("many")
    labels = ["envelope", "MPC", *[f"c{i}" for i in range(7)]]
    zp, zv = "MPC:controller.params.q_pos", "MPC:controller.params.q_vel"
    rows = []
    for i, lab in enumerate(labels):
        points = [(1e2, 1.0), (1e4, 100.0), (1e6, 1e4)] if lab == "MPC" else [(None, None)]
        for j, (qp, qv) in enumerate(points):
            err = 0.01 * math.log10(qp) if qp else 0.005 * (i + 1)
            rec = synthetic(lab, envelope=lab == "envelope", err=err, seed=i)
            rid = f"r{i}_{j}"
            rec.save(out / "runs" / f"{rid}.npz")
            rows.append(
                {
                    "id": rid,
                    "label": lab,
                    "controller": "envelope" if lab == "envelope" else "pd",
                    "case": "",
                    "rig": "two_cable",
                    "seed": 0,
                    "status": "ok",
                    "message": "",
                    zp: qp,
                    zv: qv,
                    "wall_time": 0.1,
                    **_metrics(rec),
                    "settle_x": 0.0,
                    "settle_z": 1.0 + 0.1 * i + 0.01 * j,
                }
            )
    _write_summary(out / "summary.csv", rows)
    return out


def test_every_label_in_the_glance_figure(many_dir):
    from reports import report

    report.make_report(many_dir, jobs=1)
    contents = json.loads((many_dir / "report" / "contents.json").read_text())
    names = [c["name"] for c in contents if c["kind"] == "figure"]
    assert "glance_two_cable" in names and "compare_two_cable" in names
    svg = (many_dir / "report" / "figures" / "glance_two_cable.svg").read_text()
    labels = {r["label"] for r in read_summary(many_dir / "summary.csv")}
    assert len(labels) == 9
    # MPC's own sweep: each of its 3 runs a row of its own, named by its q_pos (q_vel goes
    # with it in lock-step), never one "MPC" row with its first run's values
    labels = labels - {"MPC"} | {"MPC q_pos=100", "MPC q_pos=1e4", "MPC q_pos=1e6"}
    # every label is a tick of the dot chart (SVG text is drawn as glyph paths: check the plan)
    plan = report._plan(
        many_dir, read_summary(many_dir / "summary.csv"), *_plan_args(many_dir, report)
    )
    glance = next(j for j in plan if j.name == "glance_two_cable")
    assert [lab for lab, _ in glance.payload["runs"]][0] == "envelope"
    assert {lab for lab, _ in glance.payload["runs"]} == labels
    compare = next(j for j in plan if j.name == "compare_two_cable")
    assert len(compare.payload["runs"]) <= report.COMPARE_LABELS
    assert svg


def _plan_args(d, report):
    rows = read_summary(d / "summary.csv")
    roles = classify_columns(rows)
    roles["panel_params"] = report.panel_params(rows, roles)
    panels, _ = report._panels(rows, roles)
    return roles, panels, Palette(), 0.01, "max_err_z", "settle_z"


def test_zip_sweep_for_one_label_gets_a_plot(many_dir):
    from reports import report

    rows = read_summary(many_dir / "summary.csv")
    roles = classify_columns(rows)
    axes = report.sweep_axes(rows, roles["params"], "label")
    assert list(axes) == [("controller.params.q_pos", ("controller.params.q_vel",))]
    plan = report._plan(many_dir, rows, *_plan_args(many_dir, report))
    (job,) = [j for j in plan if j.kind == "sweep"]
    assert job.name == "sweep_controller_params_q_pos_two_cable"
    assert "q_vel" in job.caption and "MPC" in job.caption and job.payload["logx"]
    fig = report.figure_of(job.kind, job.payload, ())
    ax_err, settle = fig.axes
    (mpc,) = [ln for ln in ax_err.get_lines() if ln.get_label() == "MPC"]
    np.testing.assert_allclose(mpc.get_xdata(), [1e2, 1e4, 1e6])
    np.testing.assert_allclose(mpc.get_ydata(), [20.0, 40.0, 60.0])  # mm
    assert ax_err.get_xscale() == "log"
    (ref,) = [ln for ln in ax_err.get_lines() if ln.get_gid() == "reference"]
    np.testing.assert_allclose(ref.get_ydata(), [5.0, 5.0])
    (mpc_s,) = [ln for ln in settle.get_lines() if ln.get_label() == "MPC"]
    np.testing.assert_allclose(mpc_s.get_ydata(), [1.1, 1.11, 1.12])
    assert "q_pos" in ax_err.get_xlabel() and "controller.params" not in ax_err.get_xlabel()


def test_summary_settle_sentence_and_targeted_sweep(many_dir):
    rows = read_summary(many_dir / "summary.csv")
    text = " ".join(summarise(rows, band=0.01))
    # One sweep point (the MPC-only keys do not split it); each MPC run named by its q_pos.
    assert (
        "returned within 1 cm for good: envelope at 1 s, MPC q_pos=100 at 1.1 s, "
        "MPC q_pos=1e4 at 1.11 s" in text
    )
    assert "envelope had the lowest max error" in text
    # The envelope's first run against each of the 3 MPC runs.
    assert "holds in 3 of 3" in text


def test_the_setup_table_names_the_tension_limit_and_the_effects():
    """A study of a sagging torque limit under sensor effects must say so in its setup table
    (a new user's report read 'box: none' and nothing else); studies without them keep the
    narrower table."""
    from reports.report import case_table

    doc = {
        "scenario": {
            "rig": "two_cable",
            "limits": {
                "tension": {
                    "torque_max": 0.2,
                    "drum_radius": 0.016,
                    "battery": {"times": [0, 6], "voltage": [24, 18]},
                }
            },
            "effects": {"sensor": {"delay": 5, "position_std": 1e-4}},
        }
    }
    headers, [row] = case_table(doc)
    cell = dict(zip(headers, row, strict=True))
    assert cell["tension limit"] == "torque 0.2 N m, drum 0.016 m, battery 24-18 V"
    assert cell["effects"] == "sensor (delay 5, position_std 0.0001)"
    headers, _ = case_table({"scenario": {"rig": "two_cable"}})
    assert "tension limit" not in headers and "effects" not in headers


def test_read_summary_keeps_name_columns_as_text(tmp_path):
    # A run id of digits and one "e" reads as a float (123e45678901 -> inf) and a case label
    # "1e3" as 1000.0: neither would name its record or its case any more.
    from reports.columns import read_summary

    path = tmp_path / "summary.csv"
    path.write_text("id,label,case,status,max_err_z\n123e45678901,PD,1e3,ok,0.5\n")
    (row,) = read_summary(path)
    assert row["id"] == "123e45678901" and row["case"] == "1e3" and row["label"] == "PD"
    assert row["max_err_z"] == 0.5
