"""Write the old-format records of tests/data with the code of that format, each beside its
arrays as a plain ``np.savez_compressed`` file (the truth the old file must load as).

Run from a checkout of the format's last commit (format 3: 0ee8ced; format 4: c30a9fe):
``PYTHONPATH=. python tests/data/make_fixtures.py OUT``. It writes
``<name>.v<FORMAT>.npz`` and its arrays for two runs: a held, every-th and labelled record.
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

assert FORMAT in (3, 4), "run with the code of the format the fixtures keep"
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
# Format 3's truth files were named <name>.arrays.npz, format 4's <name>.v4.arrays.npz.
arrays_name = "{name}.arrays.npz" if FORMAT == 3 else "{name}.v4.arrays.npz"
for name, rec in (("envelope_one_cable", env), ("pd_two_cable_noise", two)):
    path = out / f"{name}.v{FORMAT}.npz"
    rec.save(path)
    np.savez_compressed(
        out / arrays_name.format(name=name),
        **rec.arrays,
        _status=np.array(rec.status),
        _message=np.array(rec.message),
        _meta=np.array(json.dumps(rec.meta, default=json_default)),
    )
    back = Record.load(path)
    for k in rec.arrays:
        assert back.arrays[k].tobytes() == rec.arrays[k].tobytes(), k
    with np.load(path) as data:
        print(name, json.loads(str(data["_layout"][()]))["rules"])
