"""The rig figures (reports/rigfigs.py, reports/spatial.py) against the figure rules on the
shapes the short report build met (tests/test_report_build.py): a planar rig's own figure
whatever its controllers' labels, a spatial (6-DOF) rig drawn in 3-D."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from figrules import check_figure  # noqa: E402

from reports import figures as F  # noqa: E402
from study.runs.tasks import run_scenario  # noqa: E402
from study.schemas.scenario import validate_scenario  # noqa: E402

TWO_REF = {
    "kind": "stack",
    "parts": [
        {"kind": "sinusoid", "offset": 0.0, "amplitude": 0.1, "frequency": 0.2, "phase": -1.5708},
        {"kind": "quintic", "start": 0.78, "end": 0.88, "t0": 0.1, "t1": 0.3},
    ],
}


@pytest.fixture(scope="module")
def two():
    sc = {"rig": "two_cable", "reference": TWO_REF, "controller": {"name": "pd"}}
    return run_scenario(validate_scenario({**sc, "duration": 0.3, "dt": 0.002}))


@pytest.mark.parametrize(
    "labels",
    [("PD",), ("MPC (preview)",), ("tension MPC", "MPC (no preview)"), ("a much longer label",)],
)
def test_a_planar_rig_figure_keeps_its_texts_inside_whatever_the_labels(two, labels):
    """The key under the frame (a figure legend the layout makes room for): beside the frame
    of equal scale it pushed the y label off the figure for some label widths."""
    fig = F.plot_rig(dict.fromkeys(labels, two))
    assert not check_figure(fig)
    (ax,) = fig.axes
    (key,) = fig.legends
    fig.canvas.draw()
    assert key.get_window_extent().y1 <= ax.get_tightbbox().y0 + 1  # under the axes
