"""Write the format-4 records of tests/data with the format-4 code (commit c30a9fe), each beside
its arrays as a plain ``np.savez_compressed`` file (the truth the format-4 file must load as).

The runs are those of ``make_format3.py`` (a held, every-th and labelled record). Run from a
checkout of that commit: ``PYTHONPATH=. python tests/data/make_format4.py OUT``.
"""

import json
import sys
from pathlib import Path

import numpy as np

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, Quintic, one_cable, two_cable
from study.core.record import FORMAT, Record, json_default
from study.loop import simulate

assert FORMAT == 4, "run with the format-4 code"
out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
env = simulate(
    one_cable(),
    Limits(box=BoxLimit([-np.inf], [5.2])),
    EnvelopeController(params={"preset": "one_cable", "period": 0.004}),  # held and every-th
    Quintic([0.5], [1.4], 0.02, 0.1),
    0.12,
)
two = simulate(
    two_cable(),
    Limits(box=BoxLimit([-4.0, -np.inf], [4.0, 30.0])),
    ComputedTorquePD(),
    Constant([0.1, 0.7]),
    0.1,
    noise=(1e-3, 1e-2),
    seed=3,
    period=0.002,
)
two.arrays["ctrl_status"][::7] = "fallback"  # statuses as labels
for name, rec in (("envelope_one_cable", env), ("pd_two_cable_noise", two)):
    rec.save(out / f"{name}.v4.npz")
    np.savez_compressed(
        out / f"{name}.v4.arrays.npz",
        **rec.arrays,
        _status=np.array(rec.status),
        _message=np.array(rec.message),
        _meta=np.array(json.dumps(rec.meta, default=json_default)),
    )
    back = Record.load(out / f"{name}.v4.npz")
    for k in rec.arrays:
        assert back.arrays[k].tobytes() == rec.arrays[k].tobytes(), k
    with np.load(out / f"{name}.v4.npz") as data:
        print(name, json.loads(data["_layout"][()])["rules"])
