"""Issue 16's report side: the motor torque index of a drive run (the paper's Figs. 6, 9, 12)
and the robustness figures (each metric against each effect's level, per controller)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from figrules import check_figure  # noqa: E402
from test_reports import DT, synthetic  # noqa: E402

from reports import figures as F  # noqa: E402

RATED = 1.01


def drive_record(index: np.ndarray, torque_max, label="ENV"):
    """A two-cable record whose plant had a drive: ``index`` (K, 2) % as the motors recorded
    it, the driver's ``torque_max`` (N m, or a battery schedule dict), no torque limit."""
    rec = synthetic(label, drum=None)
    rec.arrays["torque_index"] = np.asarray(index, float)
    rec.meta["rig"]["drive"] = {
        "kind": "winch",
        "winch": {"drum_radius": 0.016, "rated_torque": RATED, "torque_max": torque_max},
    }
    rec.meta["limits"] = {"box": None, "tension": {"upper": 25.0}}
    return rec


def test_torque_index_of_a_drive_run_is_the_recorded_one_with_the_driver_limit():
    K = len(synthetic().t)
    t = np.arange(K) * DT
    # Not 100 F r / rated of the record's tensions (20 + t N: ~32 % at r = 0.016 m): the
    # motors' own torque (friction, drum inertia) is what the figure must show.
    index = np.column_stack((40 + 30 * np.sin(5 * t), 60 - 10 * t))
    sched = {"times": [0.0, 0.3], "values": [1.2, 0.9]}  # N m: a battery sagging
    fig = F.plot_torque_index(drive_record(index, sched))
    assert not check_figure(fig)
    for j, ax in enumerate(a for a in fig.axes if a.get_visible()):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        np.testing.assert_allclose(lines["ENV"].get_ydata(), index[:, j])
        (lim,) = [a for a in ax.get_children() if a.get_gid() == "limit"]
        np.testing.assert_allclose(
            lim.get_ydata(), 100 * np.interp(t, [0.0, 0.3], [1.2, 0.9]) / RATED
        )
        rated = lines["rated torque"]
        assert np.all(np.asarray(rated.get_ydata()) == 100.0)


def test_a_low_torque_index_is_not_flattened_by_a_far_limit():
    K = len(synthetic().t)
    index = np.full((K, 2), 10.0) + np.linspace(0, 3, K)[:, None]
    fig = F.plot_torque_index(drive_record(index, 3.03))  # driver peak 300 %
    assert not check_figure(fig)
    ax = fig.axes[0]
    assert not [a for a in ax.get_children() if a.get_gid() == "limit"]
    assert "rated torque" not in [ln.get_label() for ln in ax.get_lines()]
    assert ax.get_title(loc="right") == "peak 13 % of rated"
    lo, hi = ax.get_ylim()
    assert hi < 20


def test_a_run_without_a_torque_index_is_refused():
    with pytest.raises(ValueError, match="no record has a torque index"):
        F.plot_torque_index(synthetic(drum=None))


# ---------------------------------------------------------------------------- robustness figures
def _cases():
    import yaml

    with open("configs/robustness.yaml") as fh:
        return yaml.safe_load(fh)["sweep"]["cases"]


def test_effect_families_of_the_robustness_study():
    from reports.robustness import effect_families

    fams = {f.key: f for f in effect_families(_cases())}
    assert list(fams) == [
        "effects.sensor.position_std",
        "effects.sensor.delay",
        "effects.model.mass_fraction",
        "effects.model.anchor_offset",
        "effects.disturbances.std",
        "effects.drive.cable.EA",
        "effects.drive.winch.battery.voltage",
    ]
    noise = fams["effects.sensor.position_std"]
    # the velocity estimate without noise is the noise family's first step
    assert noise.cases == ("ideal", "vel_diff", "noise_1e-5", "noise_1e-4", "noise_1e-3")
    assert noise.levels == ("off", "0", "1e-5", "1e-4", "1e-3")
    assert fams["effects.drive.cable.EA"].levels == ("off", "1e5", "2e4", "5e3")
    assert fams["effects.drive.winch.battery.voltage"].levels == ("off", "22", "20", "18")
    assert fams["effects.model.anchor_offset"].xlabel == "Model anchor offset (m)"


def _rows():
    """Two controllers on two rigs over the delay family; B diverges at delay 10 on rig r2."""
    rows = []
    for rig, base in (("r1", 0.1), ("r2", 0.2)):
        for lab, slope in (("A", 0.01), ("B", 0.05)):
            for i, case in enumerate(("ideal", "delay_1", "delay_3", "delay_10")):
                stopped = lab == "B" and rig == "r2" and case == "delay_10"
                rows.append(
                    {
                        "id": f"{lab}-{rig}-{case}",
                        "label": lab,
                        "controller": lab.lower(),
                        "case": case,
                        "rig": rig,
                        "seed": "0",
                        "status": "diverged" if stopped else "ok",
                        "message": "",
                        "effects": case,
                        "wall_time": 1.0,
                        "max_err_z": base + slope * i,
                    }
                )
    return rows


def test_robustness_figure_draws_each_controller_and_rig_and_marks_a_stopped_run():
    from reports.robustness import effect_families, plot_robustness

    fams = effect_families([c for c in _cases() if c["label"] == "ideal" or "delay" in c["label"]])
    fig = plot_robustness(_rows(), "max_err_z", fams)
    assert not check_figure(fig)
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["off", "1", "3", "10"]
    lines = [ln for ln in ax.get_lines() if ln.get_linestyle() in ("-", "--")]
    assert len(lines) == 4  # 2 controllers x 2 rigs
    # lengths drawn in mm
    ys = sorted(tuple(np.round(ln.get_ydata() / 1e3, 9)) for ln in lines)
    want = {
        (round(b + s * i, 9) if not (s == 0.05 and b == 0.2 and i == 3) else np.nan)
        for b in (0.1, 0.2)
        for s in (0.01, 0.05)
        for i in range(4)
    }
    assert {v for y in ys for v in y if np.isfinite(v)} == {v for v in want if np.isfinite(v)}
    # the stopped run: a cross at what it measured, and no line through it
    (cross,) = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    np.testing.assert_allclose(cross.get_xydata(), [[3, 1e3 * (0.2 + 0.05 * 3)]])
    assert ax.get_ylabel() == "Max |e_z| (mm)"
    assert sum(np.isnan(ln.get_ydata()).sum() for ln in lines) == 1
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["A", "B", "r1", "r2", "run stopped"]


def test_robustness_figure_without_the_metric_is_refused():
    from reports.robustness import effect_families, plot_robustness

    with pytest.raises(ValueError, match="slack_time"):
        plot_robustness(_rows(), "slack_time", effect_families(_cases()))


def test_the_report_plans_robustness_figures_only_for_a_study_sweeping_effects(tmp_path):
    from reports.report import _draw, _robustness_jobs

    rows = _rows()
    cases = [c for c in _cases() if c["label"] == "ideal" or "delay" in c["label"]]
    jobs = _robustness_jobs({"sweep": {"cases": cases}}, rows, {}, tmp_path)
    assert [j.name for j in jobs] == ["robustness_max_err_z"]  # the one metric the rows have
    err, width, _ = _draw(jobs[0].kind, jobs[0].payload, str(tmp_path / "r.svg"), {})
    assert err == "" and width == pytest.approx(7.16) and (tmp_path / "r.svg").is_file()
    plain = [{"label": "ideal", "set": {}}, {"label": "q", "set": {"controller": {"r": 1.0}}}]
    assert _robustness_jobs({"sweep": {"cases": plain}}, rows, {}, tmp_path) == []


def test_a_flat_metric_gets_a_readable_span_whatever_its_margin():
    # The time simulated, 6 s at every level, under a margin of a tiny resolution: the axis is
    # 10 % of the value wide, not 2 margins (ticks 5.9999995 .. 6.0000010).
    from reports.robustness import _y_range

    y0, y1, widened = _y_range(np.array([6.0, 6.0, 6.0]), 1e-7)
    assert widened and y1 - y0 == pytest.approx(0.6) and y0 < 6.0 < y1
    y0, y1, _ = _y_range(np.array([50.0, 50.4]), 1.0)  # a spread within the margin: 2 margins
    assert y1 - y0 == pytest.approx(2.0)
