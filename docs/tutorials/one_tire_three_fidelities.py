# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # One tire, three fidelities
#
# The 205/55 R16 of the FE paper on three models that answer the same rigs: the rigid ring
# (`RigidRingTire`, a 5-DOF ring with tandem-cam enveloping, from the `.tir` file), the
# nonlinear ALE finite-element tire (`FETire`, coarse mesh, coupled air cavity) and its MEM
# hyper-reduction (`ReducedFETire`, trained here from static contact configurations over the
# cleat). The loop over the models below never asks which model it has: that is the point of the
# `TireModel` contract.
#
# What you should take away:
#
# 1. how to run one rig on several models and overlay the answers;
# 2. where the fidelities agree (the reduced model and its FE parent, almost everywhere) and
#    where they do not (the ring's stiffness comes from the `.tir` file, the FE tire's from its
#    layers and materials: the calibration of the ring from the FE is what closes that gap);
# 3. what each fidelity costs per run.
#
# The notebook also runs as a script and saves each figure as `tutorial_fidelities_<name>.png`.
# With `TIREMODELS_TUTORIAL_FAST=1` (the test suite) the reduction is trained with fewer
# modes per configuration. The same comparison, with more rigs, is the bundled rig study
# `tiremodels study run cross_fidelity` (`docs/studies.md`).

# %%
import os
import tempfile
import time

import matplotlib.pyplot as plt
import pandas as pd

from tiremodels.data import tire_file
from tiremodels.fetire import FETire
from tiremodels.model import TireModel
from tiremodels.mor import ReducedFETire, ReductionSettings, SnapshotPlan, train_reduction
from tiremodels.rigidring import RigidRingTire
from tiremodels.rigs import FreeRolling, Modal, RoadRun, StaticLoad
from tiremodels.road import TrapezoidCleat

FAST = os.environ.get("TIREMODELS_TUTORIAL_FAST", "") not in ("", "0")
plt.rcParams.update({"figure.dpi": 100, "axes.grid": True, "grid.alpha": 0.3})
LOAD = 4000.0  # N
CLEAT = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"
print(f"fast mode: {FAST}")


def save(fig: plt.Figure, name: str) -> None:
    """Save a figure as tutorial_fidelities_<name>.png (it stays open for the notebook)."""
    fig.savefig(f"tutorial_fidelities_{name}.png", dpi=110, bbox_inches="tight")


# %% [markdown]
# ## 1. The three models
#
# The ring and the FE tire read the same `.tir` file. The reduction is trained for the run it
# will be used on: static contact configurations of the inflated, loaded tire at 12
# equidistant positions of the cleat passing under it (from 0.15 m before to 0.15 m after
# it), their eigenmodes, a mass-orthonormal basis from both, and a sample of elements whose
# weighted forces reproduce the full model's (`docs/theory/mem.md`). It is trained once and
# saved; a design study reuses it.

# %%
path = tire_file("205/55R16")
ring = RigidRingTire.from_tir(path)
fe = FETire.from_tir(path, mesh="coarse", cavity=True)
clock = time.perf_counter()
plan = SnapshotPlan(
    road=CLEAT, speed=30 / 3.6, load=LOAD, start=0.85, distance=0.37,
    count=12, modes=20 if FAST else 30,
)  # fmt: skip
with tempfile.TemporaryDirectory() as folder:
    reduction = train_reduction(
        fe, plan, folder, ReductionSettings(basis_tolerance=1e-4, sampling_tolerance=2e-3),
        progress=False,
    )  # fmt: skip
reduced = ReducedFETire(fe, reduction)
print(f"reduction trained in {time.perf_counter() - clock:.0f} s")
models: dict[str, TireModel] = {"rigid ring": ring, "FE": fe, "reduced FE": reduced}
for name, model in models.items():
    print(f"{name:>10}: {model.describe()}")

# %% [markdown]
# ## 2. The same rigs on every model
#
# One loop: every model runs every rig, and the wall time of each run is kept.

# %%
rigs = {
    "static": StaticLoad(loads=(1000.0, 2000.0, 3000.0, 4000.0)),
    "free rolling": FreeRolling(speed=60 / 3.6, load=LOAD),
    "modes": Modal(load=LOAD, max_frequency=150.0),
    "cleat": RoadRun(
        road=TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0),
        speed=30 / 3.6, load=LOAD, start=0.7, distance=0.8,
    ),
}  # fmt: skip
results = {(m, r): models[m].run(rig) for m in models for r, rig in rigs.items()}
times = pd.DataFrame({m: {r: results[(m, r)].wall_time for r in rigs} for m in models}).round(3)
print("wall time of each run [s]")
print(times.to_string())

# %% [markdown]
# ## 3. Static stiffness
#
# The reduced model follows its parent within a fraction of a percent. The ring is softer: its
# vertical stiffness is the `.tir` file's `VERTICAL_STIFFNESS`, while the FE tire's comes from
# its inflated sidewalls, belt and tread; nobody has made them agree yet.

# %%
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
for name in models:
    curve = results[(name, "static")].curve
    left.plot(curve["deflection"] * 1e3, curve["Fz"], "o-", label=name)
    right.plot(curve["Fz"], curve["radial_stiffness"] / 1e3, "o-", label=name)
left.set(xlabel="deflection [mm]", ylabel="Fz [N]")
right.set(xlabel="Fz [N]", ylabel="radial stiffness [N/mm]")
left.legend()
fig.tight_layout()
save(fig, "static")

# %% [markdown]
# ## 4. Rolling radius and modes

# %%
table = pd.DataFrame(
    {
        name: {
            "Re at 60 km/h [mm]": results[(name, "free rolling")].effective_rolling_radius * 1e3,
            **{
                f"mode {k + 1} [Hz]": f
                for k, f in enumerate(results[(name, "modes")].modes["frequency"].iloc[:3])
            },
        }
        for name in models
    }
)
print(table.round(1).to_string())

# %% [markdown]
# ## 5. Over a cleat at 30 km/h
#
# The axle is locked at the static height of 4000 N. The FE tire and its reduction envelop
# the cleat with the same force history; the ring, with its cams and its own modes, rings at
# its own frequency.

# %%
fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
for name in models:
    run = results[(name, "cleat")].timeseries
    top.plot(run["x"], run["Fz"], label=name)
    bottom.plot(run["x"], run["Fx"], label=name)
top.set(ylabel="Fz [N]", title="10 mm cleat at 30 km/h, 4000 N")
bottom.set(xlabel="road position [m]", ylabel="Fx [N]")
top.legend()
fig.tight_layout()
save(fig, "cleat")
