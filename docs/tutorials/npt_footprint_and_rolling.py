# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A non-pneumatic tire: footprint and rolling
#
# This notebook takes the non-pneumatic tire of `tiremodels.npt` (a Michelin X-Tweel UTV
# 26x9N14 in the wheel plane) through the tests of the paper it follows
# (`../shared/seeds/002_a700d83cbb738314.txt`): press it on a flat road, look at how the
# spokes share the load, read the contact patch, and roll it with friction.
#
# What you should take away:
#
# 1. what the wheel is made of: a rigid hub, 24 pairs of thin curved polyurethane spokes, a
#    shear band (a soft layer between two stiff cord layers) and a tread;
# 2. why it is a "top loader": the spokes above the hub carry the load in tension while the
#    ones below buckle, and why that makes the wheel soften as it is pressed;
# 3. why the contact pressure is nearly uniform (the shear band works as a shear beam);
# 4. how a rolling wheel builds up a longitudinal force when it spins faster or slower than
#    it rolls, and why that takes a while (the spokes make it torsionally soft);
# 5. how free rolling and a slip sweep are found.
#
# The equations as implemented are on the theory page `docs/theory/npt.md`. The notebook also
# runs as a script (`python docs/tutorials/npt_footprint_and_rolling.py`) and saves each figure
# as `tutorial_npt_<name>.png`. With `TIREMODELS_TUTORIAL_FAST=1` (the test suite) it skips the
# free-rolling search and the slip sweep, which take a few minutes.

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tiremodels.npt import NPTTire, RollingSettings
from tiremodels.npt.plots import plot_npt_mesh
from tiremodels.rigs import FreeRolling, SlipSweep, StaticLoad

FAST = os.environ.get("TIREMODELS_TUTORIAL_FAST", "") not in ("", "0")
plt.rcParams.update({"figure.dpi": 100, "axes.grid": True, "grid.alpha": 0.3})
print(f"fast mode: {FAST}")
started = time.perf_counter()


def save(fig: plt.Figure, name: str) -> None:
    """Save a figure as tutorial_npt_<name>.png (it stays open for the notebook)."""
    fig.savefig(f"tutorial_npt_{name}.png", dpi=110, bbox_inches="tight")


# %% [markdown]
# ## 1. The wheel
#
# The defaults are the paper's: outer radius 330.2 mm, width 228.6 mm, 24 spoke pairs (one
# every 15 degrees), polyurethane with E = 62 MPa, a neo-Hookean tread, nylon cords. The
# thicknesses are not in the paper: they are chosen, and the spoke thickness is calibrated so
# that the press reproduces the paper's largest test force (`tiremodels.npt.calibration`).

# %%
tire = NPTTire.example()
print(tire.describe())
geometry = pd.Series(
    {
        name: value
        for name, value in tire.parameters.items()
        if name.endswith(("radius", "thickness", "width"))
    }
)
print((geometry * 1e3).round(2).to_string())  # mm
npt = tire.system.npt
print(f"{npt.mesh.n_nodes} nodes, {npt.mesh.n_dofs} dofs")
fig = plot_npt_mesh(npt, title="X-Tweel UTV in the wheel plane")
save(fig, "mesh")

# %% [markdown]
# ## 2. The force-deflection curve
#
# The hub is held and the road raised by the deflection (frictionless: a vertical press of a
# symmetric wheel loads no friction). The radial stiffness is the tangent `dFz/d(deflection)`
# from the linearised press. It falls as the wheel is pressed: the spokes below the hub bow
# out and carry less and less, while the upper ones, in tension, hang the hub from the band.

# %%
deflections = tuple(np.linspace(0.0025, 0.025, 10))
curve = tire.run(StaticLoad(deflections=deflections)).curve
print(curve[["deflection", "Fz", "radial_stiffness", "contact_length"]].to_string(index=False))
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
left.plot(curve["deflection"] * 1e3, curve["Fz"], "o-")
left.axhline(3563.5, color="k", ls=":", label="paper: largest test force 3563.5 N")
left.set(xlabel="deflection [mm]", ylabel="Fz [N]")
left.legend()
right.plot(curve["deflection"] * 1e3, curve["radial_stiffness"] / 1e3, "o-")
right.set(xlabel="deflection [mm]", ylabel="radial stiffness [N/mm]")
fig.tight_layout()
save(fig, "force_deflection")

# %% [markdown]
# ## 3. Who carries the load
#
# Draw the wheel pressed by 20 mm, at true scale. The spokes below the hub are bent into an S;
# the ones above are straight (in tension). The spoke forces are what the structure uses; the
# markers of the paper's DIC table sit on one spoke pair.

# %%
pressed = tire.press(0.02)
fig, (whole, zoom) = plt.subplots(1, 2, figsize=(10, 5))
plot_npt_mesh(npt, pressed.u, ax=whole, title="pressed 20 mm")
plot_npt_mesh(npt, pressed.u, ax=zoom, window=(-0.12, 0.12, -0.33, -0.15), title="bottom")
fig.tight_layout()
save(fig, "pressed")
print(tire.marker_displacements(pressed, spoke=2).round(4).to_string(index=False))

# %% [markdown]
# ## 4. The contact patch
#
# With two inextensible cord layers around a soft layer of shear modulus `G` and thickness `h`,
# the band would behave as a shear beam: a nearly uniform pressure of about `p = G h / R`
# (REFERENCE section 5), the patch growing in length with the load rather than in pressure.
# The paper's measured footprint, 5495 mm^2 at 3500 N, means 0.64 MPa on average, close to
# that estimate. Compare it with the pressure on this model's tread blocks: here the pressure
# peaks under the hub and falls off towards the ends of a longer patch, the area is about 70 %
# too large (`docs/theory/npt.md`), so the model's band bends more than a pure shear beam.

# %%
press = tire.run(StaticLoad(loads=(3500.0,)))
row = press.curve.iloc[0]
pressure = press.pressure
shear_modulus = tire.parameters["shear_layer_modulus"] / (2 * (1 + 0.48))
layer = tire.parameters["membrane_separation"]
estimate = shear_modulus * layer / tire.parameters["outer_radius"]
touching = pressure[pressure["pressure"] > 0]
length = row["contact_length"] * 1e3
print(f"deflection {row['deflection'] * 1e3:.1f} mm, contact length {length:.0f} mm")
print(f"contact area {row['contact_area'] * 1e6:.0f} mm^2 (paper: 5495 measured, 5136 FE)")
mean, peak = touching["pressure"].mean() / 1e6, touching["pressure"].max() / 1e6
print(
    f"block pressure: mean {mean:.2f} MPa, peak {peak:.2f} MPa; G h / R = {estimate / 1e6:.2f} MPa"
)
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(pressure["x"] * 1e3, pressure["pressure"] / 1e6, "o-", ms=3)
ax.axhline(estimate / 1e6, color="k", ls=":", label="G h / R")
ax.set(xlabel="x [mm]", ylabel="pressure on the blocks [MPa]", title="3500 N")
ax.legend()
save(fig, "pressure")

# %% [markdown]
# ## 5. Rolling with friction
#
# The wheel is rolled in its own (Lagrangian) frame: the hub turns by small increments and the
# road slides back by `rho` per radian of hub rotation, `rho = V / Omega`. A wheel that turns
# faster than the road moves (`rho` below the free-rolling radius) drives; one that turns
# slower brakes. The tread sticks to the road (Coulomb friction 0.8, elastic stick) and the
# force builds up as the wheel rolls on: the spokes let the band wind up against the hub, so
# the force approaches its steady value only by about 5-10 % of the gap per spoke pitch.

# %%
problem = tire.system.rolling_problem(0.02, tire.rolling)
start = problem.start(pressed.u)
fig, ax = plt.subplots(figsize=(7, 3.5))
for rho in (0.315, 0.325):
    _, rows = problem.roll(start, rho, 2 * tire.rolling.steps_per_pitch)
    history = pd.DataFrame(rows)
    ax.plot(
        np.degrees(history["theta"]), history["Fx"], "o-", ms=3, label=f"rho = {rho * 1e3:.0f} mm"
    )
ax.set(xlabel="hub rotation [deg]", ylabel="Fx [N]", title="the start of a roll at 20 mm")
ax.legend()
save(fig, "roll_start")

# %% [markdown]
# ## 6. Free rolling and the slip sweep
#
# `FreeRolling` searches `rho` for `Fx = 0` by a secant started at `R - delta/3`; each run is
# rolled to its steady pitch cycle (`docs/theory/npt.md`, section 6). `SlipSweep` then rolls at
# `rho = Re / (1 + kappa)` for each slip ratio. This takes minutes, so the fast mode skips it.

# %%
if FAST:
    print("fast mode: free rolling and the slip sweep skipped")
else:
    speed = 10.0 / 3.6
    free = tire.run(FreeRolling(speed=speed, deflection=0.02)).table.iloc[0]
    radius = free["effective_rolling_radius"] * 1e3
    print(f"free rolling: Omega {free['omega_free']:.3f} rad/s, Re {radius:.1f} mm")
    print("(paper: 8.425 rad/s, 329.7 mm)")
    fast = NPTTire(rolling=RollingSettings(drift_tolerance=0.02, branch_workers=2))
    sweep = fast.run(
        SlipSweep(
            speed=speed, deflection=0.02, slip_ratios=(-0.1, -0.04, -0.02, 0.0, 0.02, 0.04, 0.1)
        )
    ).table
    print(sweep.to_string(index=False))
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
    left.plot(sweep["slip_ratio"] * 100, sweep["Fx"], "o-")
    left.plot(
        sweep["slip_ratio"] * 100,
        0.8 * sweep["Fz"] * np.sign(sweep["slip_ratio"]),
        "k:",
        label="mu Fz",
    )
    left.set(xlabel="slip ratio [%]", ylabel="Fx [N]")
    left.legend()
    right.plot(sweep["slip_ratio"] * 100, sweep["Fz"], "o-")
    right.set(xlabel="slip ratio [%]", ylabel="Fz [N]")
    fig.tight_layout()
    save(fig, "slip_sweep")

print(f"notebook ran in {time.perf_counter() - started:.0f} s")
