# %% [markdown]
# # A small study from Python, notebook style
#
# The paper's one-cable rig lifts its 0.51 kg platform by 1 m in about 2 s while the lift force
# is boxed just above the weight (5.0 N): Limit 1 (5.2 N) and Limit 2 (5.03 N) of Section IV-A
# (`configs/section4a/one_cable_limit*.yaml`, cut to 9 s).
# The envelope controller (ENV) runs beside a linear MPC and a PID with anti-windup, on both
# limits: 3 controllers x 2 cases = 6 short runs.
#
# Run it cell by cell (VS Code, or Jupyter through jupytext: the `# %%` lines are the cells), or
# whole, from the repository root:
#
#     python examples/notebook_study.py                  # -> results/notebook_study/
#
# `CDR_EXAMPLE_OUT=/some/folder` writes elsewhere. It needs pandas:
# `pip install 'cdr-study[pandas]'`. (The run uses a process pool; as a plain script on a
# platform that spawns workers instead of forking them, macOS or Windows, run it from a notebook
# or put the cells under `if __name__ == "__main__":`.)

# %%
import os
import sys
from pathlib import Path

try:  # the summary cell needs pandas; say so before six runs, not after them
    import pandas  # noqa: F401
except ModuleNotFoundError:
    sys.exit("examples/notebook_study.py needs pandas: python -m pip install -e '.[pandas]'")

import matplotlib

matplotlib.use("Agg")  # files only; drop this line in a notebook to see the figure inline
import matplotlib.pyplot as plt

import study

OUT = Path(os.environ.get("CDR_EXAMPLE_OUT", "results/notebook_study"))

# %% [markdown]
# ## The study, as a Python dict
#
# The same document as a study YAML file (`configs/examples/sweep_demo.yaml` is one): a base
# `scenario`, the `controllers` to compare, and a `sweep` over explicit cases. `study.run`
# validates it (a mistake names its key), runs what is not in `OUT` yet, and returns the
# results; running the cell again only reloads them.

# %%
STUDY = {
    "name": "notebook_study",
    "scenario": {
        "rig": "one_cable",
        "limits": {"box": {"upper": [5.2]}},  # N on the lift force
        "reference": {"kind": "quintic", "start": 0.5, "end": 1.5, "t0": 1.0, "t1": 3.05},  # m, s
        "duration": 9.0,  # s
        "dt": 0.001,  # s, plant step
    },
    "controllers": [
        {"name": "envelope", "label": "ENV", "params": {"preset": "one_cable"}},
        {"name": "mpc_linear", "label": "MPC", "params": {"period": 0.01, "horizon": 30}},
        {"name": "pid", "label": "PID", "params": {"kp": 400.0, "kd": 40.0, "ki": 1000.0}},
    ],
    "sweep": {
        "cases": [
            {"label": "limit1", "set": {"limits.box.upper": [5.2]}},
            {"label": "limit2", "set": {"limits.box.upper": [5.03]}},
        ]
    },
    "metrics": {"band": 0.01},  # m: "returned" when |error| is back within 1 cm for good
}

res = study.run(STUDY, out=OUT, jobs=2)
print(res.describe())

# %% [markdown]
# ## The summary in pandas
#
# One row per run: its label, case and status, then every metric (`study/runs/metrics.py`):
# `max_err_z` (m), `settle_z` (s, back within the band for good), `limit_time_z` (s at the box).

# %%
df = res.to_pandas()
table = df.pivot(index="label", columns="case", values=["max_err_z", "settle_z"])
print(table.round(3))

# %% [markdown]
# The paper prints one number here: under Limit 2 the envelope controller's tracking error
# "has reached 0.89 m" (its Fig. 6), and it still returns. Every controller deviates about
# as far (the box, not the controller, decides how far behind the platform falls); they
# differ in when they are back within 1 cm.

# %%
env2 = df[(df["label"] == "ENV") & (df["case"] == "limit2")].iloc[0]
print(f"ENV, Limit 2: max |e_z| = {env2['max_err_z']:.3f} m (paper: 0.89 m)")

# %% [markdown]
# ## One run, plotted
#
# Each run's record (`.npz`) has the time series: position and reference, the envelope on the
# error, the commanded and the delivered force, the box.

# %%
rec = res.record(env2["id"])

fig, (ax_e, ax_w) = plt.subplots(2, 1, sharex=True, figsize=(6.0, 4.5), layout="constrained")
ax_e.fill_between(
    rec.t,
    rec.arrays["env_lower"][:, 0],
    rec.arrays["env_upper"][:, 0],
    color="0.85",
    label="envelope",
)
ax_e.plot(rec.t, rec.error[:, 0], label="error z - z_d")
ax_e.set_ylabel("error (m)")
ax_e.legend(loc="lower right")
ax_w.plot(rec.t, rec.arrays["w_cmd"][:, 0], label="commanded")
ax_w.plot(rec.t, rec.arrays["w_applied"][:, 0], label="delivered")
ax_w.plot(rec.t, rec.arrays["box_upper"][:, 0], "k--", lw=1, label="box")
ax_w.set_ylabel("lift force w_z (N)")
ax_w.set_xlabel("time (s)")
ax_w.legend(loc="upper right")
fig.suptitle("ENV on the one-cable rig, Limit 2 (5.03 N)")
figure = OUT / "env_limit2.png"
fig.savefig(figure, dpi=150)
print(f"figure: {figure}")
