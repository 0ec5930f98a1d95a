# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Inflate, load and roll an FE tire
#
# This notebook takes the finite-element tire of `tiremodels.fetire` through the steps every
# tire simulation starts with: build the mesh, inflate it, press it onto a flat road, roll it
# freely, look at its vibration modes, and roll it over a cleat. The tire is the bundled
# 205/55 R16 (`tiremodels/data/tires/205_55R16.tir`) of the ALE finite-element paper the
# project follows, on a rigid rim, at 2.0 bar and 4000 N, meshed coarsely so that the whole
# notebook runs in well under a minute.
#
# What you should take away:
#
# 1. what the wheel-plane model is made of (tread and belt quads, cord layers, an inflated
#    sidewall membrane, the air cavity) and why the mesh is fine only at the bottom;
# 2. why a tire gets stiffer when it is inflated harder;
# 3. that the mean contact pressure of a tire is close to its inflation pressure;
# 4. why a rolling tire's effective radius lies between its loaded and unloaded radius;
# 5. which modes a tire has below 250 Hz, and how load and rolling change them;
# 6. what the hub feels when the tire hits a small obstacle at 80 km/h.
#
# The equations, exactly as the code implements them, are on the theory page
# `docs/theory/fe.md` (the FE core behind it: `fe_core.md`, `fe_ale.md`, `fe_contact.md`,
# `fe_acoustics.md`, `fe_solvers.md`).
#
# The notebook also runs as a plain script
# (`python docs/tutorials/fe_tire_inflate_load_roll.py`); it saves each figure as
# `tutorial_fe_tire_<name>.png` in the working directory. With the environment variable
# `TIREMODELS_TUTORIAL_FAST=1` the cleat run is shorter and the rolling modal analysis is
# skipped (the test suite does this).

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection, PolyCollection

from tiremodels.fe.elements import line2_inflated_membrane
from tiremodels.fetire import PARAMETER_UNITS, FETire
from tiremodels.rigs import FreeRolling, Modal, RoadRun, StaticLoad
from tiremodels.road import FlatRoad, TrapezoidCleat
from tiremodels.signals import amplitude_spectrum, find_peak

FAST = os.environ.get("TIREMODELS_TUTORIAL_FAST", "") not in ("", "0")
#: recorded duration of the cleat run [s]
RUN_DURATION = 0.1 if FAST else 0.15

LOAD = 4000.0  # vertical load [N], the paper's test load
SPEED = 80.0 / 3.6  # rolling speed [m/s], the paper's 80 km/h
plt.rcParams.update({"figure.dpi": 100, "axes.grid": True, "grid.alpha": 0.3})
print(f"fast mode: {FAST}")
started = time.perf_counter()


def save(fig: plt.Figure, name: str) -> None:
    """Save a figure as tutorial_fe_tire_<name>.png (it stays open for the notebook)."""
    fig.savefig(f"tutorial_fe_tire_{name}.png", dpi=110, bbox_inches="tight")


# %% [markdown]
# ## 1. The tire and its parameters
#
# `FETire.example()` reads the bundled `.tir` file and derives everything else. A `.tir` file
# holds the outer dimensions, the belt mass and the inflation pressure, but not the layer
# thicknesses or the rubber and cord stiffnesses an FE model needs; those are typical values for
# passenger-car radials, each with its origin on the theory page (section "Parameters").

# %%
tire = FETire.example()
print(tire.describe())
system = tire.system  # the assembled FE system, built on first use
section = system.section
shown = (
    "inflation_pressure", "tread_thickness", "tread_shear_modulus", "belt_thickness",
    "belt_membrane_stiffness", "belt_density", "sidewall_arc_length",
    "sidewall_radial_stiffness", "contact_penalty", "friction", "damping_ratio",
)  # fmt: skip
print(
    pd.DataFrame(
        [(name, tire.parameters[name], PARAMETER_UNITS[name]) for name in shown],
        columns=["parameter", "value", "unit"],
    ).to_string(index=False, float_format="{:.4g}".format)
)
print(
    f"\nradii: tread {section.outer_radius:.4f} m, belt {section.belt_outer_radius:.4f} m, "
    f"inner liner {section.inner_radius:.4f} m, flange top (bead) {section.bead_radius:.4f} m, "
    f"rim {section.rim_radius:.4f} m"
)
print(
    f"widths: tread/belt slab {section.tread_width:.3f} m, rim {section.rim_width:.3f} m, "
    f"cavity slab {section.cavity_width:.3f} m; "
    f"sidewall meridian {section.sidewall_arc_length:.4f} m"
)

# %% [markdown]
# ## 2. The mesh: fine where the road is
#
# The model lives in the wheel plane (x forward, z up, axle at the origin). From the inside
# out: the **bead** ring (the rim flange top, held by the rigid rim), the **sidewall** (one
# line element per angle from bead to belt, an inflated membrane plus springs), the **belt**
# (one layer of quads with a steel-cord truss layer on each face) and the **tread** (quads).
# The air **cavity** has its own mesh between rim and inner liner.
#
# The mesh does not rotate: in the ALE description the material flows through a mesh fixed in
# space. The road therefore always touches the same elements at the bottom, and only there does
# the mesh need to be fine (12 mm on the coarse mesh, graded to 7.5 degrees elsewhere).

# %%
mesh = system.mesh
nodes = mesh.nodes
cavity_mesh = system.tire_mesh.cavity
contact = system.contact_nodes
print(
    f"structure: {mesh.n_nodes} nodes, {mesh.n_dofs} dofs; "
    f"{len(mesh.blocks['tread'])} tread + {len(mesh.blocks['belt'])} belt quads, "
    f"{len(mesh.blocks['sidewall'])} sidewall elements; {contact.size} contact nodes; "
    f"cavity: {cavity_mesh.n_nodes} pressure dofs"
)
spacing = np.diff(nodes[contact, 0])
print(
    f"tread node spacing in the window: {spacing.min() * 1e3:.1f} to {spacing.max() * 1e3:.1f} mm"
)


def draw_mesh(ax: plt.Axes) -> None:
    """The structure and the cavity mesh in the reference configuration."""
    ax.add_collection(PolyCollection(cavity_mesh.nodes[cavity_mesh.blocks["air"]],
                                     facecolor="#dceefb", edgecolor="#9cc3e0", lw=0.4,
                                     label="air cavity"))  # fmt: skip
    ax.add_collection(PolyCollection(nodes[mesh.blocks["tread"]], facecolor="0.75",
                                     edgecolor="k", lw=0.5, label="tread quads"))  # fmt: skip
    ax.add_collection(PolyCollection(nodes[mesh.blocks["belt"]], facecolor="#f4a261",
                                     edgecolor="k", lw=0.5, label="belt quads"))  # fmt: skip
    ax.add_collection(LineCollection(nodes[mesh.blocks["belt_outer_ply"]], colors="C3", lw=1.2,
                                     label="cord layers (truss)"))  # fmt: skip
    ax.add_collection(LineCollection(nodes[mesh.blocks["belt_inner_ply"]], colors="C3", lw=1.2))
    ax.add_collection(LineCollection(nodes[mesh.blocks["sidewall"]], colors="C2", lw=0.8,
                                     label="sidewall (membrane + springs)"))  # fmt: skip
    bead = nodes[mesh.node_sets["bead"]]
    ax.plot(bead[:, 0], bead[:, 1], "s", color="k", ms=2.5, label="bead nodes (held)")
    ax.plot(nodes[contact, 0], nodes[contact, 1], "o", color="C0", ms=3, label="contact nodes")
    ax.set_aspect("equal")
    ax.set(xlabel="x [m]", ylabel="z [m]")


fig, (ax_all, ax_zoom) = plt.subplots(1, 2, figsize=(13, 6), width_ratios=[1, 1.35])
draw_mesh(ax_all)
ax_all.set(xlim=(-0.34, 0.34), ylim=(-0.34, 0.34), title="Coarse mesh of the 205/55 R16")
ax_all.legend(loc="center", fontsize=8, framealpha=0.95)
draw_mesh(ax_zoom)
ax_zoom.set(xlim=(-0.17, 0.17), ylim=(-0.325, -0.19),
            title="Zoom on the contact window (graded to 12 mm)")  # fmt: skip
fig.tight_layout()
save(fig, "mesh")

# %% [markdown]
# Two things to notice. The sidewall elements are straight lines from the bead to the inner
# liner: they are not drawn as the bulged sidewall they stand for (the sidewall's shape is in
# the element's equations, section 3). And the cavity mesh shares its outer nodes with the
# inner liner, so the air pressure and the belt motion can be coupled node by node.

# %% [markdown]
# ## 3. Inflation: why pressure makes a tire stiff
#
# Inflating does two things in the model. The pressure pushes the inner liner outward (a
# *follower* load that turns with the surface), which puts the belt cords in tension. And it
# tensions the sidewall. A sidewall is a thin cord-rubber membrane that can hardly stretch;
# under pressure $p$ its meridian of length $l$ takes the shape of a circular arc over the
# chord $c$ between bead and belt edge. The element `line2_inflated_membrane` has the energy
# $\Pi = -p\,\text{depth}\,A(c)$ ($A$ the area between arc and chord), so it pulls its ends
# together with the chord force
#
# $$N = p\,\text{depth}\,\rho\cos\varphi,$$
#
# with $\rho$ the arc radius and $\varphi$ its half angle. Both $N$ and its slope $dN/dc$ are
# proportional to $p$. That is the *pneumatic* stiffness of a tire: the harder it is inflated,
# the harder it resists a belt moving towards the rim. The first figure evaluates one membrane
# element directly; the table inflates the whole tire at 2.0 and 2.5 bar.

# %%
arc = section.sidewall_arc_length
offset = section.sidewall_offset
chords = np.linspace(0.65, 0.97, 120) * arc
strip = {}
for pressure in (2.0e5, 2.5e5):
    # one sidewall strip 1 m deep, bead at the origin, belt end radially above it at distance
    # d (the chord is c = sqrt(d^2 + a^2) with the axial offset a of bead and belt edge)
    d = np.sqrt(chords**2 - offset**2)
    coords = np.zeros((chords.size, 2, 2))
    coords[:, 1, 1] = d
    out = line2_inflated_membrane(coords, np.zeros_like(coords), pressure, arc, 1.0, offset)
    force = out.residual[:, 3] * chords / d  # chord force N [N per m of circumference]
    radial = out.tangent[:, 3, 3]  # stiffness against a radial belt motion [N/m per m]
    strip[pressure] = (force, radial)

rows = []
inflated = {}
for pressure in (2.0e5, 2.5e5):
    model = tire.with_parameters(inflation_pressure=pressure)
    u = model.system.inflated()
    radius = model.system.inflated_radius()
    inflated[pressure] = model
    membrane = model.system.assembler.element_arrays("sidewall_membrane", u)
    liner = model.system.tire_mesh.ring_tributary(section.inner_radius)
    chord_force = float(np.mean(np.linalg.norm(membrane.residual[:, 2:], axis=1) / liner))
    cords = sum(
        float(np.mean(np.linalg.norm(model.system.assembler.element_arrays(g, u).residual[:, 2:],
                                     axis=1)))
        for g in ("belt_inner_ply", "belt_outer_ply")
    )  # fmt: skip
    current = section.inner_radius + u[2 * mesh.node_sets["inner_liner"][0]]
    bead = section.bead_radius
    rows.append(
        {
            "pressure [bar]": pressure / 1e5,
            "inflated radius [mm]": radius * 1e3,
            "growth [mm]": (radius - section.outer_radius) * 1e3,
            "sidewall chord [mm]": np.hypot(current - bead, offset) * 1e3,
            "sidewall force, both sides [N/m]": chord_force,
            "belt cord tension [N]": cords,
        }
    )
inflation = pd.DataFrame(rows)
print(f"unloaded, uninflated radius R0 = {section.outer_radius * 1e3:.2f} mm")
print(inflation.to_string(index=False, float_format="{:.4g}".format))

fig, (ax_n, ax_k) = plt.subplots(1, 2, figsize=(11, 3.8))
chord_now = inflation["sidewall chord [mm]"].iloc[0] / 1e3
for pressure, (force, slope) in strip.items():
    ax_n.plot(chords / arc, force / 1e3, label=f"{pressure / 1e5:.1f} bar")
    ax_k.plot(chords / arc, slope / 1e6, label=f"{pressure / 1e5:.1f} bar")
for ax in (ax_n, ax_k):
    ax.axvline(chord_now / arc, color="k", ls=":", lw=1, label="inflated tire")
    ax.set(xlabel="chord / meridian length c / l [-]")
    ax.legend(fontsize=8)
ax_n.set(ylabel="chord force N [kN per m of circumference]",
         title="One sidewall: its pull on the belt")  # fmt: skip
ax_k.set(ylabel="radial stiffness [MN/m per m of circumference]",
         title="One sidewall: stiffness against radial belt motion")  # fmt: skip
fig.tight_layout()
save(fig, "inflation")

# %% [markdown]
# Inflation changes the radius by less than a millimetre: the steel-cord belt is almost
# inextensible (its circumferential stiffness $E t$ is 16 MN/m). What changes a lot are the
# forces: the cords carry several kN, and the sidewall pulls on the belt with about
# $p\,(2\rho\cos\varphi)$, i.e. about 11 kN per metre of circumference at 2 bar. The chord
# force and its stiffness scale with the pressure (25 % more at 2.5 bar), and the stiffness
# rises steeply as the sidewall is pulled straighter: an inextensible membrane cannot be pulled
# straight at all, and the element refuses chords beyond 99.5 % of the arc.

# %% [markdown]
# ## 4. Pressing onto a flat road
#
# `StaticLoad(loads=...)` raises a flat road until the vertical contact force equals the load
# (a secant iteration on the deflection; every deflection is a nonlinear solve with Newton).
# The contact is a penalty law: a tread node that penetrates the road by $g$ feels the pressure
# $k_p\,g$ with $k_p = 2\cdot10^9$ Pa/m, i.e. about 0.1 mm of penetration at 2 bar. The result
# holds the load-deflection curve and the contact pressure at each node.

# %%
static = {}
for pressure, model in inflated.items():
    static[pressure] = model.run(StaticLoad(loads=(LOAD,)))
curve = static[2.0e5].curve.iloc[0]
print(
    f"2.0 bar, {LOAD:.0f} N: deflection {curve['deflection'] * 1e3:.2f} mm, "
    f"secant stiffness {curve['Fz'] / curve['deflection'] / 1e3:.1f} kN/m, "
    f"tangent stiffness {curve['radial_stiffness'] / 1e3:.1f} kN/m, "
    f"contact length {curve['contact_length'] * 1e3:.1f} mm"
)
summary = []
for pressure, result in static.items():
    row = result.curve.iloc[0]
    mean_pressure = row["Fz"] / row["contact_area"]
    summary.append(
        {
            "inflation [bar]": pressure / 1e5,
            "deflection [mm]": row["deflection"] * 1e3,
            "Fz / deflection [kN/m]": row["Fz"] / row["deflection"] / 1e3,
            "contact length [mm]": row["contact_length"] * 1e3,
            "mean contact pressure [bar]": mean_pressure / 1e5,
            "peak contact pressure [bar]": result.pressure["pressure"].max() / 1e5,
        }
    )
print(pd.DataFrame(summary).to_string(index=False, float_format="{:.3g}".format))

state = system.press_to_load(FlatRoad(), LOAD)  # the same state, for the deformed shape
loaded = nodes + state.u.reshape(-1, 2)
at_rest = nodes + system.inflated().reshape(-1, 2)

fig, (ax_shape, ax_p) = plt.subplots(1, 2, figsize=(12, 4.2), width_ratios=[1.2, 1])
for positions, style, label in ((at_rest, ":", "inflated, unloaded"), (loaded, "-", "loaded")):
    quads = positions[mesh.blocks["tread"]]
    ax_shape.add_collection(PolyCollection(quads, facecolor="0.85" if style == "-" else "none",
                                           edgecolor="k" if style == "-" else "C0",
                                           linestyle=style, lw=0.6, label=label))  # fmt: skip
    ax_shape.add_collection(PolyCollection(positions[mesh.blocks["belt"]],
                                           facecolor="#f4a261" if style == "-" else "none",
                                           edgecolor="k" if style == "-" else "C0",
                                           linestyle=style, lw=0.6))  # fmt: skip
road_level = -system.inflated_radius() + state.deflection
ax_shape.axhline(road_level, color="C3", lw=2, label="road")
title = f"Tread and belt at the bottom, {LOAD:.0f} N, 2.0 bar (z stretched)"
ax_shape.set(xlim=(-0.16, 0.16), ylim=(-0.325, -0.285), xlabel="x [m]", ylabel="z [m]", title=title)
ax_shape.legend(loc="lower left", fontsize=8)
for pressure, result in static.items():
    distribution = result.pressure
    ax_p.plot(distribution["x"] * 1e3, distribution["pressure"] / 1e5, "o-", ms=3,
              label=f"inflation {pressure / 1e5:.1f} bar")  # fmt: skip
    ax_p.axhline(pressure / 1e5, color=ax_p.lines[-1].get_color(), ls=":", lw=1)
ax_p.set(xlabel="x [mm] (0 under the axle)", ylabel="contact pressure [bar]",
         title=f"Contact pressure at {LOAD:.0f} N (dotted: inflation)")  # fmt: skip
ax_p.legend(fontsize=8)
fig.tight_layout()
save(fig, "press")

# %% [markdown]
# At 4000 N the tire deflects about 16 mm at 2.0 bar and 13.6 mm at 2.5 bar: the harder
# inflated tire is about 17 % stiffer, the pneumatic stiffness of section 3 at work (the
# `.tir` law $C_z (1 + p_{Fz1}\,dp_i)$ with `PFZ1` = 0.71 predicts 18 %). The *mean* contact
# pressure, load over the contact area, is close to the inflation pressure: a membrane can only
# press on the road with about the pressure that is inside it; the belt's bending stiffness and
# the tread let it deviate a little. The pressure is nearly uniform over the middle of the
# patch, 0.3-0.5 bar above the inflation pressure, and falls to zero within one or two node
# spacings at the edges, where the belt bends away from the road. Each marker is one
# tread node 12 mm from the next: the coarse mesh resolves the patch with about ten nodes.

# %% [markdown]
# ## 5. Free rolling at 80 km/h
#
# On the non-rotating mesh a rolling tire is a *steady* state: the material flows through the
# mesh with the spin $\Omega$ and the displacement field does not change in time. The equations
# gain the ALE inertia terms (centrifugal load, convective softening; `docs/theory/fe_ale.md`),
# and the tread nodes in contact slip on the road with
# $v_\text{slip} = v_x + V$. `FreeRolling` looks for the spin at which the road's friction
# force on the tire vanishes, $F_x = 0$: the tire neither drives nor brakes.

# %%
rolling = tire.run(FreeRolling(speed=SPEED, load=LOAD)).table.iloc[0]
R_free = system.inflated_radius()
R_loaded = R_free - rolling["deflection"]
print(
    f"omega_free = {rolling['omega_free']:.3f} rad/s, "
    f"effective rolling radius Re = V / omega = {rolling['effective_rolling_radius'] * 1e3:.2f} mm"
)
print(
    f"inflated radius {R_free * 1e3:.2f} mm, loaded radius R - delta = {R_loaded * 1e3:.2f} mm, "
    f"R - delta / 3 = {(R_free - rolling['deflection'] / 3) * 1e3:.2f} mm; "
    f"Fx left over {rolling['Fx_residual']:.2f} N"
)

# %% [markdown]
# A rigid wheel of the loaded radius would roll with $R_e = R - \delta$, an undeformable one
# with $R_e = R$. The tire lies in between, within a millimetre of the textbook estimate
# $R - \delta/3$, because its belt is nearly inextensible: the tread in the patch cannot
# shorten to the chord of the flattened bottom, so it passes through the patch at nearly the
# speed of the belt, and one wheel turn lays about one belt circumference onto the road.

# %% [markdown]
# ## 6. Vibration modes
#
# `Modal` linearises the model about a state (the rim held) and solves the eigenproblem of
# the structure; the cavity modes are computed separately, on the deformed cavity. Three
# states: standing unloaded, standing loaded, and rolling loaded at 80 km/h (a gyroscopic
# eigenproblem; skipped in fast mode).

# %%
cases = {"unloaded": Modal(), f"{LOAD:.0f} N": Modal(load=LOAD)}
if not FAST:
    cases[f"{LOAD:.0f} N, 80 km/h"] = Modal(load=LOAD, speed=SPEED)
# rows of the table: a name and the labels of the Modal rig it collects (lowest two shown)
wanted = {
    "rotational": ("rotational",),
    "fore-aft / vertical": ("fore-aft", "vertical"),
    "belt n=2": ("belt n=2",),
    "belt n=3": ("belt n=3",),
    "cavity n=1": ("cavity n=1", "cavity n=1 fore-aft", "cavity n=1 vertical"),
}
table = {}
for name, rig in cases.items():
    modes = tire.run(rig).modes
    column = {}
    for row, labels in wanted.items():
        found = modes.loc[modes["label"].isin(labels), "frequency"]
        column[row] = " / ".join(f"{f:.1f}" for f in found.iloc[:2]) if len(found) else "-"
    table[name] = column
modes_table = pd.DataFrame(table)
modes_table.index.name = "mode [Hz]"
print(modes_table.to_string())
unloaded = tire.run(Modal()).modes
print("\nall modes below 250 Hz, unloaded:")
print(unloaded[unloaded["frequency"] < 250.0].to_string(index=False, float_format="{:.3f}".format))

# %% [markdown]
# How to read the table (pairs are listed "lower / higher"):
#
# * **rotational** (about 38 Hz): the belt turns against the rim, the sidewall shears;
# * **fore-aft / vertical** (about 70 Hz unloaded): the belt translates on the sidewall as a
#   rigid ring. Unloaded they coincide (the tire is round); the contact stiffens the vertical
#   one more, so under load they split (72 Hz fore-aft, 76 Hz vertical);
# * **belt n = 2, 3, ...**: the belt bends into 2, 3, ... waves around the circumference; each
#   is a pair (sine and cosine) that the contact splits;
# * **cavity n = 1** (about 217 Hz): one acoustic wavelength around the torus of air,
#   $f \approx c / (2\pi R_m)$. Under load the flattened cavity splits it into a lower
#   fore-aft and a higher vertical mode; when rolling, the air turns with the tire and the pair
#   splits into waves running with and against the rotation, $f \pm \Omega / 2\pi$
#   ($\Omega / 2\pi$ = 11.4 Hz at 80 km/h; with the load split on top the pair is 24 Hz
#   apart).
#
# The damping ratios come from the Rayleigh damping (4 % at 50 and 300 Hz, less in between);
# the cavity has no damping. Rolling changes the belt modes too: the gyroscopic terms split
# every belt pair into a forward and a backward travelling wave. A travelling wave has no fixed
# direction, so in the rolling column "fore-aft" and "vertical" (and the belt orders) are only
# approximate names. The rotational mode and the cavity mode fall in the ranges of the
# literature (35-45 Hz and 215-220 Hz, REFERENCE section 4); the translational modes lie a
# little below the literature range at 2.0 bar (70-76 Hz against 75-100 Hz) and inside it at
# 2.5 bar.

# %% [markdown]
# ## 7. Rolling over a cleat
#
# Finally a short road run: the tire rolls at 80 km/h onto a 10 mm high trapezoidal cleat
# (50 mm top, 10 mm ramps). The rig presses the free-rolling tire to 4000 N, locks the axle at
# that height and holds the spin; the run starts from that steady state on a short flat
# lead-in. Every time step (2000 per second) is a nonlinear solve of the structure, the contact
# and the air cavity together (generalized-alpha). The hub forces are the reactions at the
# held bead nodes plus the push of the cavity's acoustic pressure on the rigid rim.
#
# The run starts 0.6 m (27 ms) before the cleat, so the record opens with the steady state. The
# steady state is computed on a flat road at the median height of the road within 0.5 m of the
# start (here simply 0; a cleat inside that metre would not shift a median either), and a
# simulated lead-in of 0.05 s rolls the tire from it onto the road.

# %%
cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
rig = RoadRun(road=cleat, speed=SPEED, load=LOAD, start=0.4, duration=RUN_DURATION,
              sample_rate=2000.0)  # fmt: skip
clock = time.perf_counter()
run = tire.run(rig)
series = run.timeseries
samples = series.shape[0] - 1
print(
    f"road run: {time.perf_counter() - clock:.1f} s wall time, "
    f"{run.info['newton_iterations']} Newton iterations for {samples} samples"
)
steady = series.iloc[0]
print(f"before the cleat: Fz = {steady['Fz']:.1f} N, Fx = {steady['Fx']:.1f} N")
print(
    f"over the cleat: Fz {series['Fz'].min():.0f} .. {series['Fz'].max():.0f} N, "
    f"Fx {series['Fx'].min():.0f} .. {series['Fx'].max():.0f} N"
)
hit = (cleat.start - rig.start) / SPEED  # the cleat's up-ramp under the axle [s]
after = series["t"] > hit + 0.015  # once the cleat has left the contact patch
rate = rig.sample_rate
spectrum = amplitude_spectrum(series.loc[after, "Fz"] - steady["Fz"], rate, window="hann",
                              pad_to=2048)  # fmt: skip
peak = find_peak(spectrum, 40.0, 200.0)
record = after.sum() / rate
print(
    f"Fz after the cleat rings at {peak.frequency:.0f} Hz "
    f"(record {record * 1e3:.0f} ms, resolution ~{1 / record:.0f} Hz)"
)

fig, (ax_z, ax_x, ax_road) = plt.subplots(3, 1, figsize=(9, 8), sharex=True,
                                          height_ratios=[1, 1, 0.45])  # fmt: skip
t_ms = series["t"] * 1e3
ax_z.plot(t_ms, series["Fz"], color="C0", label="hub Fz")
ax_z.axhline(LOAD, color="0.5", ls=":", lw=1, label=f"{LOAD:.0f} N")
ax_z.set(ylabel="Fz [N]", title="80 km/h over a 10 mm cleat, axle locked at 4000 N, 2.0 bar")
ax_x.plot(t_ms, series["Fx"], color="C1", label="hub Fx")
ax_x.axhline(0.0, color="0.5", ls=":", lw=1)
ax_x.set(ylabel="Fx [N]")
ax_road.fill_between(t_ms, cleat.height(series["x"]) * 1e3, color="0.6",
                     label="cleat under the axle")  # fmt: skip
ax_road.set(xlabel="time [ms]", ylabel="road [mm]", ylim=(0, 14))
for ax in (ax_z, ax_x, ax_road):
    ax.axvline(hit * 1e3, color="C3", ls="--", lw=1)
    ax.legend(loc="upper right", fontsize=8)
fig.tight_layout()
save(fig, "cleat")

# %% [markdown]
# Before the cleat the hub feels the 4000 N of the free-rolling state on the road, and an `Fx`
# of well under 1 N, the tolerance of the free-rolling search. That needs a balanced wheel: the
# coarse mesh's polygonal ring has its mass centre 0.27 mm below the axle, and at 80 km/h its
# centrifugal load would pull the hub down by 10.6 N (3 N on the medium mesh), a
# discretisation artefact. The model removes that resultant, as balancing weights on a real
# wheel would (theory page, section 5.1).
#
# Read the curves in the order the tire meets the cleat. The contact patch is about 115 mm
# long, so the front of the patch reaches the cleat about 3 ms *before* the axle is over it
# (the dashed line) and `Fz` starts to rise. While the cleat passes under the patch `Fz` peaks
# at about 1.6 times the load; as it leaves, the belt springs back and `Fz` drops well below
# the load. `Fx` stays small at first, then swings strongly rearward and forward: the cleat
# throws the belt back and the belt swings on its sidewalls. After the cleat the belt rings at
# about 73 Hz, the translational modes of the loaded, rolling tire (72.7 and 74.9 Hz at 80 km/h,
# section 6), and each swing is about a fifth smaller than the one before: a damping ratio of
# about 4 %, a little more than the 3.2 % the Rayleigh damping gives near 73 Hz. The cleat is
# shorter than the contact patch, and the penalty contact sees the road averaged over 22 mm
# (the road travel in two time steps), so the cleat is wrapped by the tread rather than
# followed point by point: the enveloping that rigid-ring models need cams for comes out of the
# FE contact by itself.

# %% [markdown]
# ## What this model leaves out
#
# * **In-plane only.** The model is a slab in the wheel plane: no lateral force, camber or
#   width effects; the sidewall's 3-D shape enters only through the membrane element.
# * **Friction is regularised.** Below about 0.5 m/s of slip the friction force is viscous
#   (`tanh(v / 0.5 m/s)`), so a tread node never really sticks; this keeps Newton converging in
#   a few iterations per time step, but it smears the stick/slip pattern in the patch.
# * **Spin and axle are held.** In a road run the wheel spins at the free-rolling speed and the
#   axle does not move, as on a drum rig with a locked spindle and no wheel inertia.
# * **Modes are computed uncoupled.** The structure (rim held) and the cavity (rigid walls) are
#   separate eigenproblems; the road runs do couple them.
# * **Coarse mesh.** The coarse mesh resolves road wavelengths down to about 24 mm (two node
#   spacings); the "medium" and "fine" meshes (`FETire.from_tir(..., mesh="medium")`) change
#   the vertical stiffness by less than 0.3 % but cost more per time step.
#
# All of these, and where the code's equations come from, are on `docs/theory/fe.md`.

# %%
print(f"notebook run time: {time.perf_counter() - started:.1f} s")
print("figures written:")
for name in sorted(os.listdir(".")):
    if name.startswith("tutorial_fe_tire_") and name.endswith(".png"):
        print(" ", name)
