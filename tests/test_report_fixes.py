"""A new user's section IV-B report (cases x controllers, no effect swept) and own-controller
study: what the report chooses to draw and say for a study of that shape."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from reports import robustness as RB  # noqa: E402

#: The repository's root: the shipped configs are read from there, wherever pytest runs.
ROOT = Path(__file__).resolve().parents[1]


def _cases(path: str) -> list[dict]:
    with open(ROOT / path) as fh:
        return yaml.safe_load(fh)["sweep"]["cases"]


# ------------------------------------------------------------- 1. results at a glance
def test_section4b_sweeps_no_effect_level_but_the_robustness_study_does():
    # section IV-B's torque cases set the bench's sensor and drive on their own rig, limits
    # and reference: a case, not a level; their "off" would be another rig's box case.
    s4b = _cases("configs/section4b.yaml")
    assert RB.sets_effects(s4b)
    assert not RB.sweeps_effects(s4b)
    assert RB.effect_families(s4b) == []
    fams = {f.key: f for f in RB.effect_families(_cases("configs/robustness.yaml"))}
    assert fams["effects.sensor.delay"].levels == ("off", "1", "3", "10")
    assert len(fams) == 7


def test_a_case_with_effects_of_its_own_next_to_a_plain_case_is_no_family():
    cases = [
        {"label": "box", "set": {"rig": "two_cable"}},
        {"label": "bench", "set": {"rig": "four_cable", "effects": {"sensor": {"delay": 1}}}},
    ]
    assert not RB.sweeps_effects(cases)
    # the same rig for both: the bench is the box case with an effect, a level
    cases[1]["set"]["rig"] = "two_cable"
    (fam,) = RB.effect_families(cases)
    assert fam.cases == ("box", "bench") and fam.levels == ("off", "bench")


def _torque_rows():
    rows = []
    for case, rig in (("two_printed", "two_cable"), ("two_torque", "two_cable")):
        for lab in ("ENV", "MPC"):
            rows.append({
                "id": f"{lab}-{case}", "label": lab, "case": case, "rig": rig, "status": "ok",
                "max_err_z": 0.01 if lab == "ENV" else 0.02,
                "torque_index_max": 40.0 if case == "two_torque" else "",
            })  # fmt: skip
    return rows


def test_section4b_plans_no_effect_level_figure_and_keeps_its_torque_index(tmp_path):
    from reports.sweepjobs import _robustness_jobs

    config = {"sweep": {"cases": _cases("configs/section4b.yaml")}}
    jobs = _robustness_jobs(config, _torque_rows(), {}, tmp_path)
    assert [j.kind for j in jobs] == ["torque_index"]


def test_the_glance_lead_names_only_the_figures_the_section_holds():
    from reports.pages import _glance_lead

    lead = _glance_lead({"glance"})
    assert lead.startswith("One figure per case: each controller's worst error")
    assert "swept" not in lead and "effect" not in lead
    both = _glance_lead({"robustness", "glance", "sweep"})
    assert both.startswith("First each metric against each effect's level")
    assert both.index("one figure per case") < both.index("each swept setting")


def test_robustness_legend_fits_the_figure_and_tells_its_settings_apart():
    from reports.style import Palette

    rows = []
    for case in ("ideal", "delay_1"):
        for lab in ("ENV 1 ms", "ENV 10 ms", "MPC (preview)", "MPC (no preview)", "PID", "LQR"):
            for q in ("100.0", "1000.0", "10000.0"):
                for rig in ("two_cable", "four_cable"):
                    rows.append({
                        "id": f"{lab}{q}{rig}{case}", "label": lab, "case": case, "rig": rig,
                        "status": "ok", "message": "", "q_pos": q, "wall_time": 1.0,
                        "max_err_z": 0.01 * len(lab),
                    })  # fmt: skip
    cases = [{"label": "ideal", "set": {}}, {"label": "delay_1", "set": {"effects": {"sensor":
             {"delay": 1}}}}]  # fmt: skip
    fig = RB.plot_robustness(rows, "max_err_z", RB.effect_families(cases), palette=Palette())
    fig.draw_without_rendering()
    (leg,) = fig.legends
    box, page = leg.get_window_extent(), fig.bbox
    assert box.x0 >= page.x0 - 0.5 and box.x1 <= page.x1 + 0.5  # no entry cut at an edge
    texts = [t.get_text() for t in leg.get_texts()]
    assert "two-cable, q_pos=100.0" in texts  # six settings: rig and weight
    assert len(set(texts)) == len(texts)
    # colour and dash pattern (a custom pattern's get_linestyle reads "--" for all of them)
    styles = [(h.get_color(), repr(h._unscaled_dash_pattern)) for h in leg.legend_handles]
    assert len(set(styles)) == len(styles)  # every entry its own sample


# ------------------------------------------------------------- 2. page 1's tie margins
def _tie(case: str, metric: str, within: float):
    from reports import claimtypes as T
    from reports.answer import CaseAnswer

    return CaseAnswer(case, metric, "ENV", "MPC", 0.1, 0.1, 0.0, T.TIE, within)


def test_the_verdict_says_each_ties_margin_as_the_table_prints_it():
    from reports.answer import _cell, _metric_clause

    # section IV-B: three two-cable ties at +-0.1 mm, one four-cable tie at +-4.55 mm
    group = [_tie(f"c{k}", "max_err_z", 1e-4) for k in range(3)]
    group.append(_tie("c3", "max_err_z", 4.55e-3))
    text = _metric_clause(group, {}, 9)
    assert "each within its case's margin: 0.1 mm in 3, 4.55 mm in 1" in text
    assert "within the margin of 4.55 mm" not in text
    for a in group:  # the table's cell, the same number
        m = "0.1" if a.within < 1e-3 else "4.55"
        assert f"±{m} mm" in _cell(a)
    one = _metric_clause([_tie("c0", "settle_z", 0.01), _tie("c1", "settle_z", 0.01)], {}, 5)
    assert "within the margin of 0.01 s" in one


# ------------------------------------------------------------- 3. a failed run loses
def _texts(ax) -> dict[str, str]:
    return {t.get_text(): t.get_color() for t in ax.texts}


def test_a_diverged_run_is_drawn_as_failed_and_loses_in_the_glance():
    from figrules import check_figure

    from reports import glance as G

    # section IV-B, four_printed: ENV 10 ms diverged at 0.26 s having moved ~0 mm; every
    # finished run is ~450 mm off. Its 0 mm is no win: the claims' rule, a failed run loses.
    runs = [
        ("ENV 1 ms", {"status": "ok", "max_err_z": 0.4508}),
        ("ENV 10 ms", {"status": "diverged", "max_err_z": 1e-5}),
        ("MPC", {"status": "ok", "max_err_z": 0.4510}),
    ]
    metric = [("max_err_z", "max |e_z| (mm)", 1e3, "mm")]
    fig = G.plot_glance(runs, metric, "ENV 1 ms")
    assert not check_figure(fig)
    ax = fig.axes[0]
    texts = _texts(ax)
    assert not [t for t in texts if "450" in t]  # no difference of what it measured
    assert texts["diverged: loses"] == G._WIN
    (cross,) = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    np.testing.assert_allclose(cross.get_xydata(), [[1e-2, 1.0]])  # where it stopped, its row
    # the reference failed: it loses to a run that finished; two failed runs tie
    runs2 = [("ENV 10 ms", {"status": "diverged", "max_err_z": 1e-5}), runs[0],
             ("PID", {"status": "hit_floor", "max_err_z": 0.2})]  # fmt: skip
    texts2 = _texts(G.plot_glance(runs2, metric, "ENV 10 ms").axes[0])
    assert texts2["wins: ref. diverged"] == G._LOSE
    assert texts2["both failed: tie"] == G.TIE_GREY


# ------------------------------------------------------------- 4. page 1's figure
def _point(kind, metric, rig, hold, head, diff, outcome="fails", within=1e-4):
    return {
        "case": f"{rig}{hold}{head}", "metric": metric, "kind": kind, "rig": rig,
        "hold": hold, "headroom": head, "label": "", "diff": diff, "within": within,
        "outcome": outcome, "best": "MPC", "why": "",
    }  # fmt: skip


def _s4b_payload() -> dict:
    """Section IV-B's page 1 (mm, s): box headrooms -0.06 .. 4 N, the four-cable under both
    holds, ties hollow at +4 N; under the torque limit ENV never back on the two-cable rig."""
    pts = []
    for m, big in (("max_err_z", 90.0), ("settle_z", 1.7)):
        pts += [_point("box", m, "two_cable", "force", h, d)
                for h, d in ((0.02, big * 0.03), (0.1, big * 0.07))]  # fmt: skip
        pts += [_point("box", m, "two_cable", "force", h, 0.0, "tie", 0.1)
                for h in (0.45, 1.0, 4.0)]  # fmt: skip
        pts += [_point("box", m, "four_cable", "tensions", -0.06, 0.0, "tie", 4.55),
                _point("box", m, "four_cable", "force", 0.2, big)]  # fmt: skip
    pts += [_point("torque", "max_err_z", "two_cable", "tensions", 0.26, 18.7),
            _point("torque", "max_err_z", "four_cable", "tensions", 0.45, 12.1),
            _point("torque", "settle_z", "two_cable", "tensions", 0.26, 1e9),
            _point("torque", "settle_z", "four_cable", "tensions", 0.45, 1.22)]  # fmt: skip
    metrics = {"max_err_z": "max |e_z| (mm)", "settle_z": "return time, z (s)"}
    return {"points": pts, "metrics": metrics, "subject": "ENV 1 ms", "cases": {}}


def _marker_boxes(ax):
    """Display boxes (px) of the markers drawn in ``ax``."""
    from matplotlib.transforms import Bbox

    dpi = ax.figure.dpi
    out = []
    for ln in ax.get_lines():
        if ln.get_marker() in (None, "", "None", " ") or not ln.get_visible():
            continue
        h = ln.get_markersize() * dpi / 72 / 2 + ln.get_markeredgewidth() * dpi / 72 / 2
        for x, y in ax.transData.transform(np.column_stack(ln.get_data()).astype(float)):
            out.append(Bbox([[x - h, y - h], [x + h, y + h]]))
    return out


def test_page_one_figure_keeps_its_markers_whole_and_clear_of_the_corner_words():
    from reports.answerfig import plot_answer

    fig = plot_answer({**_s4b_payload(), "axis": "headroom"})
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        box = ax.bbox
        corner = [t.get_window_extent(r) for t in ax.texts if "↑" in t.get_text() or
                  "↓" in t.get_text()]  # fmt: skip
        assert len(corner) == 2
        for m in _marker_boxes(ax):
            assert box.x0 - 0.5 <= m.x0 and m.x1 <= box.x1 + 0.5, ax.get_title(loc="left")
            assert box.y0 - 0.5 <= m.y0 and m.y1 <= box.y1 + 0.5, ax.get_title(loc="left")
            assert not any(m.overlaps(c) for c in corner), ax.get_title(loc="left")


def test_page_one_legend_tells_the_holds_apart():
    from reports.answerfig import plot_answer

    fig = plot_answer({**_s4b_payload(), "axis": "headroom"})
    (leg,) = fig.legends
    by = {t.get_text(): h for t, h in zip(leg.get_texts(), leg.legend_handles, strict=True)}
    force, tens = by["four-cable, force held"], by["four-cable, tensions held"]
    assert force._unscaled_dash_pattern[1] is None  # solid
    on, off = tens._unscaled_dash_pattern[1]
    # a gap shows beside the marker: each side of it is longer than one dash and one gap
    side = (leg.handlelength * leg.prop.get_size_in_points() - tens.get_markersize()) / 2
    assert side > (on + off) * tens.get_linewidth()


# ------------------------------------------------------------- 5. a label's own sweep
def _pd_rows() -> list[dict]:
    """The user's own-controller study: PD's kp swept 100, 400 beside ENV (its summary)."""
    base = {"case": "", "rig": "one_cable", "seed": "0", "status": "ok", "message": ""}
    return [
        {"id": "a", "label": "grav PD", "controller": "my_pd:GravPD", **base,
         "grav PD:controller.params.kp": "100.0", "wall_time": 0.9,
         "max_err_z": 0.3910088670804839, "settle_z": 5.397},
        {"id": "b", "label": "grav PD", "controller": "my_pd:GravPD", **base,
         "grav PD:controller.params.kp": "400.0", "wall_time": 1.1,
         "max_err_z": 0.3906959586298908, "settle_z": 4.894},
        {"id": "c", "label": "ENV", "controller": "envelope", **base,
         "grav PD:controller.params.kp": "", "wall_time": 0.04,
         "max_err_z": 0.389117454215947, "settle_z": 5.785},
    ]  # fmt: skip


def test_a_labels_own_sweep_gives_each_run_a_row_of_its_own():
    from reports.columns import classify_columns
    from reports.panels import _all_panels

    rows = _pd_rows()
    roles = classify_columns(rows)
    (panel,) = _all_panels(rows, roles).values()
    assert list(panel) == ["grav PD kp=100", "grav PD kp=400", "ENV"]
    assert [panel[k]["id"] for k in panel] == ["a", "b", "c"]


def test_the_no_claims_summary_names_each_swept_run_and_ties_within_the_margin():
    from reports.summary import summarise

    text = " ".join(summarise(_pd_rows()))
    assert "grav PD kp=100" in text and "grav PD kp=400" in text
    # 0.389 vs 0.391 m: 0.5 % apart, within 1 %: the figure's "equal within the margin"
    assert "equal within the margin" in text
    assert "lower max error" not in text and "% lower" not in text
    assert "grav PD kp=400 at 4.89 s" in text  # each run its own return time


def test_the_glance_caption_of_a_study_without_claims_names_no_claim():
    from reports.columns import classify_columns
    from reports.panels import _all_panels
    from reports.plan import _glance_jobs, _glance_metrics, _Where

    rows = _pd_rows()
    roles = classify_columns(rows)
    panels = _all_panels(rows, roles)
    refs = {k: "ENV" for k in panels}
    metrics = _glance_metrics("max_err_z", "settle_z")
    where = _Where(__import__("pathlib").Path("/nonexistent"), {})
    (job,) = _glance_jobs(where, panels, refs, roles, metrics, "settle_z", (), (0.01, None))
    assert "claim" not in job.caption
    assert "resolution and 1 %" in job.caption
    assert [lab for lab, _ in job.payload["runs"]] == ["ENV", "grav PD kp=100", "grav PD kp=400"]


# ------------------------------------------------------------- 6. Table 3's detuned weights
def _q_pos_per_case(text: str, cases: list[str]) -> dict[str, float]:
    """Read ``"q_pos 1e3 (two_printed, four_feasible), 100 (the other 9)"`` back per case."""
    import re

    part = text.split("q_pos ", 1)[1].split(";", 1)[0]
    out: dict[str, float] = {}
    for value, names in re.findall(r"([-+.\de]+) \(([^)]*)\)", part):
        if names.startswith("the other"):
            rest = [c for c in cases if c not in out]
            assert len(rest) == int(names.split()[-1])
            out.update(dict.fromkeys(rest, float(value)))
        else:
            out.update(dict.fromkeys(names.split(", "), float(value)))
    return out


def test_table_3_shows_each_detuned_weight_per_case():
    from reports.setup import controller_table

    with open(ROOT / "configs" / "section4b.yaml") as fh:
        config = yaml.safe_load(fh)
    cases = [c["label"] for c in config["sweep"]["cases"]]
    rows = {r[0]: r[2] for r in controller_table(config)[1]}
    assert rows["MPC (preview) x10"] != rows["MPC (preview)"] != rows["MPC (preview) /10"]
    for fam in ("MPC (preview)", "MPC (no preview)", "tension MPC"):
        base = _q_pos_per_case(rows[fam], cases)
        # the frozen weight of each case, from the study file itself
        for c in config["sweep"]["cases"]:
            assert base[c["label"]] == c["set"][f"{fam}:controller.params.q_pos"]
        for tag, k in (("x10", 10.0), ("/10", 0.1)):
            det = _q_pos_per_case(rows[f"{fam} {tag}"], cases)
            assert det and all(np.isclose(v, k * base[c]) for c, v in det.items()), (fam, tag)


def _marker_colors(fig) -> dict[str, str]:
    """Each glance row's marker colour, by the row's name (the y tick labels, top down)."""
    ax = fig.axes[0]
    names = [t.get_text() for t in ax.get_yticklabels()]
    dots = [ln for ln in ax.get_lines() if ln.get_marker() in ("o", "x")]
    by_y = {round(float(ln.get_ydata()[0])): ln.get_color() for ln in dots}
    n = len(names)
    return {name: str(by_y[n - 1 - i]).lower() for i, name in enumerate(names)}


def test_a_swept_run_has_one_colour_in_every_figure():
    from reports.columns import classify_columns
    from reports.glance import plot_glance
    from reports.panels import figure_names
    from reports.style import Palette

    # kp=10 and kp=400 hash to one colour: a palette of the labels alone left each figure to
    # give it to whichever of them it asked for first.
    rows = _pd_rows()
    rows[0]["grav PD:controller.params.kp"] = "10.0"
    roles = classify_columns(rows)
    colors = Palette(figure_names(rows, roles)).colors()  # what the report hands the figures
    metric = [("max_err_z", "max |e_z| (mm)", 1e3, "mm")]
    a, b, env = (("grav PD kp=10", rows[0]), ("grav PD kp=400", rows[1]), ("ENV", rows[2]))
    # two figures, as figure_of draws them: a palette rebuilt from the report's names
    one = _marker_colors(plot_glance([env, a, b], metric, "ENV", palette=Palette(colors)))
    two = _marker_colors(plot_glance([env, b], metric, "ENV", palette=Palette(colors)))
    assert one["grav PD kp=400"] == two["grav PD kp=400"]
    assert len(set(one.values())) == 3  # the two runs and ENV told apart
    # the label itself (the sweep and solve-time figures draw it) is none of its runs' colours
    assert colors["grav PD"] not in (colors["grav PD kp=10"], colors["grav PD kp=400"])


def test_a_claim_against_a_label_features_each_of_its_swept_runs():
    from reports.columns import classify_columns
    from reports.plan import _featured

    rows = [{**_pd_rows()[2], "id": "p", "label": "PID"}, *_pd_rows()]
    roles = classify_columns(rows)
    (panel,) = __import__("reports.panels").panels._all_panels(rows, roles).values()
    assert list(panel) == ["PID", "grav PD kp=100", "grav PD kp=400", "ENV"]
    order = _featured(panel, "ENV", ["grav PD"], roles["label"])
    assert order == ["ENV", "grav PD kp=100", "grav PD kp=400", "PID"]
    assert _featured(panel, "ENV", ["grav PD kp=4*"], roles["label"])[1] == "grav PD kp=400"


def test_the_step_time_figure_names_a_swept_label_by_the_run_it_draws():
    from reports.columns import classify_columns
    from reports.panels import _all_panels
    from reports.plan import _solve_time_jobs, _Where

    rows = _pd_rows()
    panels = _all_panels(rows, classify_columns(rows))
    (job,) = _solve_time_jobs(_Where(Path("/runs"), {}), panels)
    # one entry per controller, the kp=100 run's: under its name, so in its panel colour
    assert job.payload["runs"] == {"grav PD kp=100": "/runs/runs/a.npz", "ENV": "/runs/runs/c.npz"}


def test_table_3_counts_the_cases_that_keep_the_controllers_own_weight():
    from reports.setup import controller_table

    # A sets 10, B-D set 100, E and F set nothing and run with the controller's 400: "100
    # (the other 3)" beside only A named read as B-F at 100.
    key = "M:controller.params.q_pos"
    cases = [{"label": "A", "set": {key: 10}}, *({"label": c, "set": {key: 100}} for c in "BCD")]
    config = {
        "controllers": [{"name": "mpc", "label": "M", "params": {"q_pos": 400}}],
        "sweep": {"cases": [*cases, {"label": "E"}, {"label": "F", "set": {"M:x": 1}}]},
    }
    (row,) = controller_table(config)[1]
    assert row[2].startswith("q_pos 400; per case: ")
    got = _q_pos_per_case(row[2].split("per case: ", 1)[1], list("ABCDEF"))
    assert got == {"A": 10, "B": 100, "C": 100, "D": 100, "E": 400, "F": 400}
    # a controller of its own cases: only those are counted
    config["controllers"][0]["cases"] = ["A", "B", "E"]
    (row,) = controller_table(config)[1]
    got = _q_pos_per_case(row[2].split("per case: ", 1)[1], ["A", "B", "E"])
    assert got == {"A": 10, "B": 100, "E": 400}


def test_two_rigs_noise_cases_are_a_noise_family_per_rig_never_an_axis_of_rigs():
    noise = {"effects": {"sensor": {"position_std": 1e-4}}}
    cases = [
        {"label": "ideal_two", "set": {"rig": "two_cable"}},
        {"label": "noise_two", "set": {"rig": "two_cable", **noise}},
        {"label": "ideal_four", "set": {"rig": "four_cable"}},
        {"label": "noise_four", "set": {"rig": "four_cable", **noise}},
    ]
    fams = RB.effect_families(cases)
    # each rig's noise case against its own ideal case: never ideal_two beside four_cable
    assert [f.cases for f in fams] == [("ideal_two", "noise_two"), ("ideal_four", "noise_four")]
    assert [f.where for f in fams] == ["rig=two_cable", "rig=four_cable"]
    assert all(f.key.startswith("effects.") and f.levels[0] == RB.OFF for f in fams)
    # two levels per rig: each rig's family has the noise as its axis and both its levels
    more = {"effects": {"sensor": {"position_std": 1e-3}}}
    cases += [
        {"label": "noise3_two", "set": {"rig": "two_cable", **more}},
        {"label": "noise3_four", "set": {"rig": "four_cable", **more}},
    ]
    fams = RB.effect_families(cases)
    assert [(f.key, f.cases, f.levels) for f in fams] == [
        ("effects.sensor.position_std", ("ideal_two", "noise_two", "noise3_two"),
         ("off", "1e-4", "1e-3")),
        ("effects.sensor.position_std", ("ideal_four", "noise_four", "noise3_four"),
         ("off", "1e-4", "1e-3")),
    ]  # fmt: skip
    assert fams[0].xlabel != fams[1].xlabel and "two_cable" in fams[0].xlabel


def test_a_run_never_back_wins_when_the_reference_failed():
    from figrules import check_figure

    from reports import glance as G

    # the claims' rule: a run that finished beats a reference that failed, back or not
    runs = [
        ("ENV 10 ms", {"status": "diverged", "settle_z": 0.2, "max_err_z": 1e-3}),
        ("MPC", {"status": "ok", "settle_z": float("nan"), "max_err_z": 0.3}),  # never back
        ("PID", {"status": "ok", "settle_z": 3.0, "max_err_z": 0.2}),
    ]
    metric = [("settle_z", "return time, z (s)", 1.0, "s")]
    two = [("max_err_z", "max |e_z| (mm)", 1e3, "mm"), *metric]  # as page 1: two panels
    fig = G.plot_glance(runs, two, "ENV 10 ms")
    assert not check_figure(fig)
    texts = _texts(fig.axes[1])
    assert texts["never back; wins: ref. diverged"] == G._LOSE
    fig.canvas.draw()  # the longer label still ends inside its axes
    ax = fig.axes[1]
    (t,) = [t for t in ax.texts if t.get_text().startswith("never back")]
    assert t.get_window_extent().x1 <= ax.get_window_extent().x1
    assert texts["wins: ref. diverged"] == G._LOSE
    assert "never" not in texts
    # the reference finished: never back is just that
    ok = [("ENV", {"status": "ok", "settle_z": 2.0}), runs[1]]
    assert "never" in _texts(G.plot_glance(ok, metric, "ENV").axes[0])
