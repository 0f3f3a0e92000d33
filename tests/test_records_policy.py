"""A study's ``records`` (all | failed | none), the journal that keeps record-less rows across a
kill, and Dask batches."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from scenarios import one_cable_sine
from test_runner import RaiseAt5  # hovers, raises at control step 5

import study
from study.runs.journal import JOURNAL, read_journal, read_worker_rows
from study.runs.metrics import TIMING_METRICS
from study.schemas.yamlio import ConfigError

ROOT = Path(__file__).resolve().parent.parent


def _study(records: str | None = None, seeds=(0, 1), duration: float = 1.0) -> dict:
    doc = {
        "name": "recs",
        "scenario": one_cable_sine(1.0, duration),
        "controllers": [
            {"name": "pd", "label": "soft", "params": {"kp": 100.0, "kd": 20.0}},
            {"name": f"{RaiseAt5.__module__}:RaiseAt5", "label": "raises"},
        ],
        "sweep": {"grid": {"limits.box.upper[0]": [5.05, 5.3]}, "seeds": list(seeds)},
    }
    if records is not None:
        doc["records"] = records
    return doc


def _rows(res) -> str:
    """The summary rows without wall-clock columns, as text (NaN equals NaN there)."""
    drop = {"wall_time", *TIMING_METRICS}
    rows = {r["id"]: {k: v for k, v in r.items() if k not in drop} for r in res.rows}
    return json.dumps(rows, sort_keys=True)


def _records(out: Path) -> set[str]:
    return {p.stem for p in (out / "runs").glob("*.npz")}


def test_records_none_and_failed_keep_what_they_say_and_the_same_rows(tmp_path):
    full = study.run(_study(), out=tmp_path / "all", jobs=2, progress=False)
    assert _records(tmp_path / "all") == set(full.ids)  # the default: every record
    none = study.run(_study("none"), out=tmp_path / "none", jobs=2, progress=False)
    failed = study.run(_study("failed"), out=tmp_path / "failed", jobs=2, progress=False)
    # the summary holds every run whatever is kept, its metrics computed in the worker from
    # the run's record as when the record is saved
    assert _rows(none) == _rows(full) == _rows(failed)
    assert _records(tmp_path / "none") == set()
    bad = {r["id"] for r in full.rows if r["status"] != "ok"}
    assert bad and _records(tmp_path / "failed") == bad
    assert not (tmp_path / "none" / JOURNAL).exists()  # the summary holds its rows now
    ok = next(r["id"] for r in none.rows if r["status"] == "ok")
    with pytest.raises(FileNotFoundError, match="has no record.*records"):
        none.record(ok)


def test_records_none_on_dask_keeps_no_record(tmp_path):
    pytest.importorskip("dask.distributed")
    local = study.run(_study("none"), out=tmp_path / "local", jobs=1, progress=False)
    dask = study.run(
        _study("none"),
        out=tmp_path / "dask",
        executor="dask",
        jobs=1,
        cluster_kwargs={"processes": False},
        progress=False,
    )
    assert _rows(dask) == _rows(local) and _records(tmp_path / "dask") == set()


def test_a_bad_records_value_is_one_clear_error(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(_study("some")))
    with pytest.raises(ConfigError) as err:
        study.load_study(path)
    text = str(err.value)
    assert "s.yaml" in text and "records" in text and "'all'" in text and "'none'" in text


@pytest.mark.parametrize("how", ["kill -9", "ctrl-c"])
def test_an_interrupt_loses_no_row_of_a_study_that_keeps_no_record(tmp_path, how):
    doc = _study("none", seeds=list(range(12)), duration=2.0)  # 48 runs
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    full = study.run(path, out=tmp_path / "full", jobs=2, progress=False)
    out = tmp_path / "cut"
    cmd = [sys.executable, "-m", "study", "run", str(path), "--out", str(out), "--jobs", "1"]
    proc = subprocess.Popen(
        [*cmd, "--no-report"],
        cwd=ROOT,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"},
    )
    deadline = time.monotonic() + 120

    def finished() -> set:  # what the runner's journal and the worker's row file hold
        journal = read_journal(out)[0] if (out / JOURNAL).exists() else {}
        return set(journal) | set(read_worker_rows(out / "runs"))

    # the worker's first chunk is 12 runs: its first runs end long before it comes back,
    # and only the worker's own row file holds them then
    while (
        time.monotonic() < deadline
        and len(read_worker_rows(out / "runs")) < 3
        and proc.poll() is None
    ):
        time.sleep(0.02)
    if how == "kill -9":
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its worker, mid-chunk
        proc.wait()
    else:
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
        saved = int(err.split(" of 48 run(s) are saved")[0].rsplit(" ", 1)[-1])
        assert saved >= 3, err[-500:]
    # what the pass kept: the summary after a ctrl-c, the journal and row files after a kill
    done = finished() or {r["id"] for r in study.Results.load(out).rows}
    assert 3 <= len(done) < 48, len(done)
    res = study.run(path, out=out, jobs=2, progress=False)
    man = json.loads((out / "manifest.json").read_text())
    resumed = {i for i, r in man["runs"].items() if r.get("resumed")}
    # every finished run that is a result is kept (a controller_error is run again)
    assert {i for i in done if journaled_status(full, i) == "ok"} <= resumed
    assert _rows(res) == _rows(full)
    assert not (out / JOURNAL).exists() and not read_worker_rows(out / "runs")
    assert _records(out) == set()


def journaled_status(res, run_id: str) -> str:
    return next(r["status"] for r in res.rows if r["id"] == run_id)


def test_records_all_after_none_runs_again_what_has_no_record(tmp_path):
    out = tmp_path / "o"
    first = study.run(_study("none"), out=out, jobs=2, progress=False)
    again = study.run(_study("failed"), out=out, jobs=2, progress=False)
    man = json.loads((out / "manifest.json").read_text())
    bad = {r["id"] for r in first.rows if r["status"] != "ok"}
    # the ok runs' rows are their results under 'failed' too; the failed ones run again
    # (a controller_error is retried anyway) and now keep their records
    assert {i for i, r in man["runs"].items() if not r["resumed"]} == bad
    assert _records(out) == bad and _rows(again) == _rows(first)
    study.run(_study("all"), out=out, jobs=2, progress=False)
    assert _records(out) == set(first.ids)


def _flaky(task):
    """A worker's run that fails outside the run's own guard (as a lost worker does) for one
    task: the batch holding it fails as a whole."""
    from study.runs.tasks import Result

    if task.id == "t3":
        raise OSError("worker lost")
    return Result(task.id, None, "ok", "", 0.0, {})


def test_dask_sends_batches_and_a_failed_batch_again_run_by_run():
    distributed = pytest.importorskip("dask.distributed")
    from types import SimpleNamespace

    from study.runs.runner import _dask_batches

    tasks = [SimpleNamespace(id=f"t{i}", steps=1000) for i in range(40)]
    with distributed.LocalCluster(processes=False, n_workers=1, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            sent = []
            submit = client.submit
            client.submit = lambda *a, **kw: sent.append(len(a[2])) or submit(*a, **kw)
            out = {r.id: r.status for r in _dask_batches(client, tasks, 2, _flaky, None)}
    assert sorted(out) == sorted(t.id for t in tasks)  # every run once
    assert out["t3"] == "crashed" and set(out.values()) == {"ok", "crashed"}
    first = sent[: len(sent) - sent.count(1)]
    assert len(first) < len(tasks) and max(sent) > 1  # batches, not a task per run
    assert sent.count(1) >= 1  # the failed batch, again a run at a time


def _slow_at_t1(task):
    from study.runs.tasks import Result

    if task.id == "t1":
        time.sleep(3.0)
    return Result(task.id, None, "ok", "", 0.0, {})


def test_dask_runs_past_the_studys_budget_are_timeouts_each_once():
    distributed = pytest.importorskip("dask.distributed")
    from types import SimpleNamespace

    from study.runs.runner import _dask_batches

    # runs of a whole batch's worth of steps each: one run a batch, t1 stuck past the budget
    tasks = [SimpleNamespace(id=f"t{i}", steps=10**6) for i in range(6)]
    with distributed.LocalCluster(processes=False, n_workers=1, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            out = [(r.id, r.status) for r in _dask_batches(client, tasks, 1, _slow_at_t1, 0.1)]
    ids = [i for i, _ in out]
    assert sorted(ids) == sorted(t.id for t in tasks)  # every run once
    assert dict(out)["t1"] == "timeout"


def test_each_runs_demand_comes_from_the_worker_and_survives_a_resume(tmp_path):
    from study.runs.metrics import demand_check

    out = tmp_path / "o"
    res = study.run(_study("none"), out=out, jobs=2, progress=False)
    resolved = study.load_study(_study("none"))
    expect = {}
    for run in resolved.runs:  # the demand of each run's own set-up, computed here
        s = run.spec
        rig = s.rig.build()
        d = demand_check(rig, s.limits.build(rig), s.reference.build(), s.duration, s.dt)
        expect[run.id] = (d.infeasible_time, sum(i["reason"] == "any" for i in d.intervals))
    got = {r["id"]: (r["demand_time"], r["demand_intervals"]) for r in res.rows}
    assert got == expect
    assert len({v for v in expect.values()}) == 2  # the two boxes demand differently
    groups = json.loads((out / "demand.json").read_text())["groups"]
    assert sorted(rid for g in groups for rid in g["runs"]) == sorted(expect)
    assert len(groups) == 2  # one per set-up (the seeds and controllers share theirs)
    # a second pass resumes every run: the demand is the first pass's, not lost
    again = study.run(_study("none"), out=out, jobs=2, progress=False)
    assert {r["id"]: (r["demand_time"], r["demand_intervals"]) for r in again.rows} == expect
    assert json.loads((out / "demand.json").read_text())["groups"] == groups


def test_force_keeps_the_rows_of_the_runs_both_studies_have(tmp_path, capsys):
    out = tmp_path / "o"
    first = study.run(_study("none", seeds=(0, 1)), out=out, jobs=2, progress=False)
    more = study.run(_study("none", seeds=(0, 1, 2)), out=out, jobs=2, progress=False, force=True)
    assert "keeping the rows of its 8 run(s) that are this study's" in capsys.readouterr().err
    man = json.loads((out / "manifest.json").read_text())
    resumed = {i for i, r in man["runs"].items() if r.get("resumed")}
    ok = {r["id"] for r in first.rows if r["status"] == "ok"}
    assert resumed == ok and len(more) == 12  # seed 2's runs and the faults ran
    assert json.loads(_rows(first))  # the kept rows are the first pass's
    assert {i: r for i, r in json.loads(_rows(more)).items() if i in ok} == {
        i: r for i, r in json.loads(_rows(first)).items() if i in ok
    }


def test_the_result_tables_units_come_from_the_rigs_without_records(tmp_path):
    from types import SimpleNamespace

    from study.cli import _dof_units
    from study.schemas.scenario import RigSpec

    def run(preset):
        return SimpleNamespace(spec=SimpleNamespace(rig=RigSpec(preset=preset)),
                               scenario={"rig": {"preset": preset}})  # fmt: skip

    resolved = SimpleNamespace(runs=[run("cogiro"), run("two_cable"), run("cogiro")])
    results = SimpleNamespace(out=tmp_path, rows=[])  # no record to read units from
    units = _dof_units(results, resolved)
    assert units["x"] == units["z"] == "m"
    assert units["phi"] == units["theta"] == units["psi"] == "rad"


@pytest.mark.parametrize("records", ["none", "failed"])
def test_the_report_of_a_study_without_records_leaves_their_figures_out_not_failed(
    tmp_path, records
):
    from reports import make_report

    out = tmp_path / "o"
    study.run(_study(records), out=out, jobs=2, progress=False)
    pdf = make_report(out)
    contents = json.loads((pdf.parent / "contents.json").read_text())
    assert not [c for c in contents if c.get("kind") == "failed figure"]
    text = (pdf.parent / "report.typ").read_text()
    assert f"(records: {records}); the summary's figures and tables hold every run" in text
    assert pdf.is_file() and any(c.get("kind") == "figure" for c in contents)


def _killed_after_its_runs(monkeypatch):
    """A pass that ends as a kill -9 right after its last result would: nothing of its end
    (summary, manifest, demand, the journal's and workers' files removed) is written."""
    from study.runs import journal, runner

    for name in ("_write_summary_rows", "_write_manifest", "remove_worker_rows"):
        monkeypatch.setattr(runner, name, lambda *a, **k: None)
    monkeypatch.setattr(runner.DemandBook, "write", lambda *a, **k: None)
    monkeypatch.setattr(journal.Journal, "remove", lambda self: self.close())


def test_a_faults_row_outlives_a_killed_pass_and_an_interrupted_rerun(tmp_path, monkeypatch):
    # records: none, a run that raises: a fault (run again) whose row is all there is of it
    from study.runs import runner
    from study.runs.runner import saved_rows

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(_study("none", seeds=[0])))
    out = tmp_path / "o"
    resolved = study.load_study(path)
    with monkeypatch.context() as m:
        _killed_after_its_runs(m)
        with pytest.raises(Exception):  # noqa: B017 - the summary a pass ends with is missing
            runner.run_study(resolved, out, jobs=1, progress=False)
    faults = {r.id for r in resolved.runs if r.label == "raises"}
    assert saved_rows(out) == {r.id for r in resolved.runs} - faults  # the results, not faults

    def interrupted(*args, **kwargs):  # Ctrl-C as the runs start
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(runner, "_start_runs", interrupted)
    with pytest.raises(KeyboardInterrupt):
        runner.run_study(resolved, out, jobs=1, progress=False)
    rows = {r["id"]: r["status"] for r in study.Results.load(out).rows}
    assert set(rows) == {r.id for r in resolved.runs}
    assert {rows[i] for i in faults} == {"controller_error"}
