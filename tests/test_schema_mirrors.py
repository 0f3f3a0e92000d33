"""The YAML schemas that mirror a physics class must not drift from it.

``RigSpec`` (``study/schemas/scenario.py``) restates the constructor of the rig classes so that
a config is checked, with key paths, before anything is built. The fact "what a rig takes" thus
lives in the plant classes; these tests catch a key added to one and not the other.
"""

from __future__ import annotations

import dataclasses

import pytest

from plants import Rig
from plants.rigid import RigidRig
from study.schemas.scenario import RigSpec

# Keys of the schema that are not constructor arguments: the preset's name picks the factory.
_SCHEMA_ONLY = {"preset"}


def _init_fields(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.init}


def test_every_rig_key_is_a_constructor_argument():
    point, rigid = _init_fields(Rig), _init_fields(RigidRig)
    keys = set(RigSpec.model_fields) - _SCHEMA_ONLY
    assert keys <= point | rigid, f"RigSpec keys no rig class takes: {sorted(keys - point - rigid)}"


@pytest.mark.parametrize("cls", [Rig, RigidRig])
def test_every_constructor_argument_is_a_rig_key(cls):
    """A rig argument the schema does not know cannot be set from YAML (or is silently fixed)."""
    missing = _init_fields(cls) - set(RigSpec.model_fields)
    assert not missing, f"{cls.__name__} arguments RigSpec lacks: {sorted(missing)}"


def test_a_custom_rig_passes_every_key_through():
    spec = RigSpec(
        anchors=[[-1.0, 2.0], [1.0, 2.0]],
        mass=0.7,
        gravity=9.0,
        dof_names=["a", "b"],
        frame_lower=[-2.0, -1.0],
        frame_upper=[2.0, 3.0],
        tension_min=0.5,
        preload=1.5,
        name="mine",
    )
    rig = spec.build()
    assert (rig.name, rig.mass, rig.gravity, rig.dof_names) == ("mine", 0.7, 9.0, ("a", "b"))
    assert (rig.tension_min, rig.preload) == (0.5, 1.5)
    assert rig.frame_lower.tolist() == [-2.0, -1.0] and rig.frame_upper.tolist() == [2.0, 3.0]
