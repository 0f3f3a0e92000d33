"""``cdr-study plot RUN.npz``: a quick look at one record, to a file (or the screen)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from figrules import check_figure  # noqa: E402
from scenarios import two_cable_step  # noqa: E402

from reports.quicklook import load_record, quicklook  # noqa: E402
from study.cli import main  # noqa: E402
from study.runs.tasks import run_scenario
from study.schemas.scenario import validate_scenario  # noqa: E402

SCENARIO = {
    "name": "ql",
    **two_cable_step(0.83, 0.2, 1.0, 2.5, dt=0.002),
    "controller": {"name": "envelope", "params": {"preset": "two_cable"}},
}


@pytest.fixture(scope="module")
def record_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("ql") / "run.npz"
    run_scenario(validate_scenario(SCENARIO)).save(path)
    return path


def test_plot_writes_png_and_pdf(record_path, tmp_path, capsys):
    png = tmp_path / "fig.png"
    assert main(["plot", str(record_path), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in capsys.readouterr().out
    pdf = tmp_path / "sub" / "fig.pdf"  # the folder is created
    assert main(["plot", str(record_path), "--out", str(pdf)]) == 0
    from pypdf import PdfReader

    assert len(PdfReader(pdf).pages) == 1


def test_quicklook_content_and_rules(record_path):
    rec = load_record(record_path)
    fig = quicklook(rec)
    assert check_figure(fig) == []
    axes = [ax for ax in fig.axes if ax.get_visible()]
    # 2 DOF x (trajectory, error, force) + 2 cables.
    assert len(axes) == 3 * 2 + 2
    letters = [ax.get_title(loc="left")[:3] for ax in axes]
    assert letters == [f"({chr(97 + i)})" for i in range(len(axes))]
    # The error panels carry the envelope band, in mm, of this record.
    err_z = axes[3]
    (band,) = [c for c in err_z.collections if c.get_gid() == "envelope"]
    ys = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
    assert ys.max() == pytest.approx(1e3 * np.nanmax(rec.env_upper[:, 1]), rel=1e-6)
    # The force panel draws the z box bounds.
    lims = [ln for ln in axes[5].get_lines() if ln.get_gid() == "limit"]
    assert sorted(round(float(ln.get_ydata()[0]), 2) for ln in lims) == [28.9, 29.42]


@pytest.mark.parametrize(
    "make, args, message",
    [
        (None, ["missing.npz", "--out", "x.png"], "no such record"),
        ("garbage", ["bad.npz", "--out", "x.png"], "not a .npz record"),
        ("record", ["run.npz", "--out", "x.jpg"], "expected a file ending in .png"),
        ("record", ["run.npz", "--band", "-1", "--out", "x.png"], "--band"),
        ("record", ["run.npz"], "no screen"),  # Agg: nothing to show on
    ],
)
def test_bad_input_is_one_line_exit_2(make, args, message, record_path, tmp_path, capsys):
    if make == "garbage":
        (tmp_path / "bad.npz").write_text("not a record")
    elif make == "record":
        (tmp_path / "run.npz").write_bytes(record_path.read_bytes())
    args = [
        str(tmp_path / args[0]),
        *[a if not a.startswith("x.") else str(tmp_path / a) for a in args[1:]],
    ]
    assert main(["plot", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_study_runs_title_names_its_case(tmp_path):
    # A study's record keeps its run's case (the worker's meta): the title names the run as
    # the end of `cdr-study run` does, label / case.
    from study.runs.runner import execute_run
    from study.runs.tasks import Task

    spec = validate_scenario(SCENARIO)
    rec = execute_run(Task("r1", spec, "s", "ENV", case="two_printed")).record
    assert rec.meta["case"] == "two_printed"
    assert quicklook(rec)._suptitle.get_text() == "ql: ENV / two_printed"
    rec = execute_run(Task("r2", spec, "s", "ENV")).record  # no case: none named
    assert "case" not in rec.meta and quicklook(rec)._suptitle.get_text() == "ql: ENV"


def test_an_envelope_cut_in_one_panel_is_one_legend_entry():
    # One panel per DOF draws the band, cut at 3x max |e| in one of them: the legend has one
    # entry for it (said cut), in either order of the panels.
    from reports.figbase import _Key

    for cuts in ((False, True), (True, False), (True, True), (False, False)):
        key = _Key()
        key.target()
        for cut in cuts:
            key.band("ENV 10 ms", "#0077bb", cut=cut)
        bands = [n for n in key.styles if "envelope" in n]
        name = "ENV 10 ms envelope" + (" (cut at 3x max |e|)" if any(cuts) else "")
        assert bands == [name], (cuts, bands)
        assert list(key.styles)[0] == "target"  # the entries' order is kept
