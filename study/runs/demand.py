"""The demand check of a study's runs, computed where the runs run.

:func:`study.runs.metrics.demand_check` asks whether a run's reference can be tracked at all
within its limits (its feed-forward ``m (xd'' - g)`` against the box and the tensions). It
depends on the run's rig, limits, reference, duration and dt only: runs that share those share
it. It used to be computed in the runner before the first worker started, once per distinct
set-up; a Monte Carlo sweep whose every run has its own mass and box has as many set-ups as
runs, and the runner spent more time on them than the workers on the simulations. Now each
worker computes the demand of the runs it runs (:func:`scenario_demand`, once per distinct
set-up in its process) and hands it back with the run's metrics; the runner keeps what comes
back (:class:`DemandBook`) and writes ``demand.json`` at the end of the pass, grouped by
set-up as before.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..schemas.study import run_id

__all__ = ["DemandBook", "demand_key", "scenario_demand"]

#: The demands computed in this process, by set-up (:func:`demand_key`).
_CACHE: dict[str, dict] = {}
#: Set-ups kept at most, then the cache starts again (a long sweep of distinct set-ups).
CACHE_MAX = 1024
#: The keys of a scenario the demand depends on.
_PARTS = ("rig", "limits", "reference", "duration", "dt")


def demand_key(scenario) -> str:
    """The set-up of a validated scenario the demand depends on, as a short hash."""
    doc = scenario.model_dump(mode="json", include=set(_PARTS))
    return run_id(doc)


def scenario_demand(scenario, parts=None) -> tuple[str, dict]:
    """``(set-up key, demand)`` of a validated scenario: the demand check's JSON
    (:meth:`~study.runs.metrics.DemandResult.to_json`) on the plain rig (no realism effects:
    the reference's own demand), cached per set-up in this process.

    ``parts`` (:class:`~study.schemas.scenario.BuiltParts`): where the run of this scenario
    built its rig, limits and reference (a worker's). The check takes the same objects, so
    that the reference's samples on the run's grid are the run's (``Reference.sample`` keeps
    its last grid's) and nothing is built twice; without ``parts`` they are built here.
    """
    from ..schemas.scenario import BuiltParts
    from .metrics import demand_check

    key = demand_key(scenario)
    hit = _CACHE.get(key)
    if hit is None:
        if len(_CACHE) >= CACHE_MAX:
            _CACHE.clear()
        rig, limits, reference = scenario.shared_parts(BuiltParts() if parts is None else parts)
        res = demand_check(rig, limits, reference, scenario.duration, scenario.dt)
        hit = _CACHE[key] = {"rig": rig.name, **res.to_json()}
    return key, hit


class DemandBook:
    """The runner's demands of a pass: per run id, its set-up key and demand.

    Filled from an earlier pass's ``demand.json`` (:meth:`read`), the workers' results
    (:meth:`add`) and, for a run resumed from its record that no earlier pass checked, in
    this process (:meth:`of`).
    """

    def __init__(self) -> None:
        self.key: dict[str, str] = {}
        self.demand: dict[str, dict] = {}

    def add(self, run_id_: str, key: str, demand: dict | None) -> None:
        if demand is not None:
            self.key[run_id_], self.demand[run_id_] = key, demand

    def of(self, run) -> dict:
        """The demand of a study run (:class:`~study.schemas.study.StudyRun`), computed here
        when no worker or earlier pass gave it."""
        if run.id not in self.demand:
            from ..schemas.scenario import validate_scenario

            spec = run.spec if run.spec is not None else validate_scenario(run.scenario)
            self.add(run.id, *scenario_demand(spec))
        return self.demand[run.id]

    def read(self, path: Path, run_ids: set[str]) -> None:
        """Take the demands an earlier pass wrote for runs of this study (a file that cannot
        be read is no loss: the runs' demands are computed again)."""
        try:
            groups = json.loads(Path(path).read_text())["groups"]
        except (OSError, ValueError, KeyError, TypeError):
            return
        for group in groups if isinstance(groups, list) else []:
            if not isinstance(group, dict) or not isinstance(group.get("runs"), list):
                continue
            key = group.get("key")
            if not isinstance(key, str) or not key:
                continue  # an older runner's group: its runs' demands are computed again
            demand = {k: v for k, v in group.items() if k not in ("runs", "key")}
            for rid in group["runs"]:
                if rid in run_ids:
                    self.add(rid, key, demand)

    def write(self, path: Path, order: list[str], write_text) -> None:
        """``demand.json``: one group per set-up, its runs in the study's ``order``."""
        groups: dict[str, dict] = {}
        for rid in order:
            if rid not in self.demand:
                continue
            key = self.key[rid]
            group = groups.setdefault(key, {"key": key, **self.demand[rid], "runs": []})
            group["runs"].append(rid)
        doc = {
            "doc": "intervals where the reference's feed-forward m (xd'' - g) violates the "
            "limits: no controller can track it there (reason 'any' is the union)",
            "groups": list(groups.values()),
        }
        write_text(path, json.dumps(doc, indent=1, allow_nan=True) + "\n")
