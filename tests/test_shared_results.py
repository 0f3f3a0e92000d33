"""Results are for sharing: the files the package writes get the mode a plain open() gives."""

from __future__ import annotations

import os

from study.core.resultsio import atomic_write


def test_atomic_writes_take_the_umask_mode_not_mkstemps_private_one(tmp_path):
    old = os.umask(0o022)
    try:
        import study.core.resultsio as rio

        saved, rio._UMASK = rio._UMASK, 0o022
        try:
            path = atomic_write(tmp_path / "summary.csv", "a,b\n1,2\n")
        finally:
            rio._UMASK = saved
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644
    assert path.read_text() == "a,b\n1,2\n"


# ---------------------------------------------------------------------------- retry of faults
def _flaky_study(tmp_path):
    (tmp_path / "flaky_ctrl.py").write_text(
        "import os\n"
        "import numpy as np\n"
        "from controllers import Command, Controller\n"
        "class Flaky(Controller):\n"
        "    name = 'flaky'\n"
        "    def reset(self, ctx):\n"
        "        self.w = ctx.rig.mass * -ctx.rig.g_vec\n"
        "    def step(self, obs):\n"
        "        if os.environ.get('CDR_FLAKY') == '1' and obs.k == 3:\n"
        "            raise RuntimeError('bug at step 3')\n"
        "        return Command(self.w.copy())\n"
    )
    return {
        "name": "flaky",
        "scenario": {
            "name": "hover",
            "rig": "one_cable",
            "reference": {"kind": "constant", "position": [0.5]},
            "duration": 0.05,
            "dt": 0.001,
        },
        "controllers": [
            {"name": "flaky_ctrl:Flaky", "label": "F"},
            {"name": "pd", "label": "PD"},
        ],
    }


def test_a_run_that_failed_by_a_fault_runs_again_after_the_fix(tmp_path, monkeypatch):
    from reports.tables import read_summary
    from study.runs import runner
    from study.schemas import study as studyconfig

    monkeypatch.syspath_prepend(str(tmp_path))
    doc = _flaky_study(tmp_path)
    out = tmp_path / "res"
    monkeypatch.setenv("CDR_FLAKY", "1")
    runner.run_study(studyconfig.load_study(doc), out, jobs=1, progress=False)
    first = {r["label"]: r["status"] for r in read_summary(out / "summary.csv")}
    assert first == {"F": "controller_error", "PD": "ok"}
    monkeypatch.setenv("CDR_FLAKY", "0")  # the user fixes the bug and reruns
    runner.run_study(studyconfig.load_study(doc), out, jobs=1, progress=False)
    second = {r["label"]: r["status"] for r in read_summary(out / "summary.csv")}
    assert second == {"F": "ok", "PD": "ok"}
    man = __import__("json").loads((out / "manifest.json").read_text())
    assert man["n_retried"] == 1 and man["n_resumed"] == 1


# ---------------------------------------------------------------------------- wrong command
def test_a_file_given_to_the_wrong_command_says_which_command_to_use(capsys):
    from study.cli import main

    assert main(["simulate", "configs/examples/sweep_demo.yaml"]) == 2
    err = capsys.readouterr().err
    assert "looks like a study file" in err and "cdr-study run" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["run", "configs/section4a/one_cable_limit2.yaml", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "looks like a scenario file" in err and "cdr-study simulate" in err
