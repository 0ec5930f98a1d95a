# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A rigid-ring tire over a cleat
#
# This notebook rolls one passenger-car tire over one small obstacle and explains every curve
# that comes out. The tire is the 205/60 R15 of the bundled file
# `tiremodels/data/tires/205_60R15.tir`, whose values equal the TNO MF-Swift 6.2 example file;
# the model is `tiremodels.rigidring.RigidRingTire`, a 2-D, five-degree-of-freedom SWIFT-type
# rigid ring with tandem elliptical cam enveloping. The obstacle is a trapezoidal cleat, 10 mm
# high, 50 mm long on top with 10 mm ramps, rolled over at 1.12 km/h (quasi-static) and at
# 60 km/h (dynamic), on a drum-like rig whose axle is held at a fixed height.
#
# What you should take away:
#
# 1. where the ring's springs and dampers come from (a handful of `.tir` keys);
# 2. why the tire "sees" a smoother, wider and lower road than the cleat (enveloping);
# 3. why the longitudinal force dips and then rises over a cleat even at walking speed;
# 4. which vibration modes the cleat excites at speed, and how to find them in a spectrum.
#
# The equations, and which of them are this project's interpretations, are on the theory page
# `docs/theory/rigid_ring.md` (ring) and `docs/theory/enveloping.md` (cams).
#
# The notebook also runs as a plain script (`python docs/tutorials/rigid_ring_cleat.py`); it
# saves each figure as `tutorial_rigid_ring_<name>.png` in the working directory. With the
# environment variable `TIREMODELS_TUTORIAL_FAST=1` it uses fewer points and fewer timing
# repeats (the test suite does this).

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tiremodels.rigidring import RigidRingTire
from tiremodels.rigs import Modal, RoadRun, StaticLoad
from tiremodels.road import TrapezoidCleat
from tiremodels.signals import amplitude_spectrum, find_peak

FAST = os.environ.get("TIREMODELS_TUTORIAL_FAST", "") not in ("", "0")
#: static press points, enveloping grid spacing [m], low-speed output rate [Hz], timing repeats
STATIC_POINTS = 6 if FAST else 25
ROAD_STEP = 2e-3 if FAST else 0.5e-3
LOW_SPEED_RATE = 100.0 if FAST else 200.0
REPEATS = 1 if FAST else 5

LOAD = 4000.0  # vertical load of every run [N]
plt.rcParams.update({"figure.dpi": 100, "axes.grid": True, "grid.alpha": 0.3})
print(f"fast mode: {FAST}")


def save(fig: plt.Figure, name: str) -> None:
    """Save a figure as tutorial_rigid_ring_<name>.png (it stays open for the notebook)."""
    fig.savefig(f"tutorial_rigid_ring_{name}.png", dpi=110, bbox_inches="tight")


# %% [markdown]
# ## 1. The tire and its ring parameters
#
# `RigidRingTire.example()` reads the bundled `.tir` file. The ring uses only a few of its
# keys directly:
#
# | key | meaning |
# |---|---|
# | `FREQ_LONG` | eigenfrequency of the belt translating fore-aft (and vertically) on the rim [Hz] |
# | `FREQ_WINDUP` | eigenfrequency of the belt rotating against the rim (wind-up) [Hz] |
# | `DAMP_LONG`, `DAMP_WINDUP` | damping ratios of those two modes [-] |
# | `DAMP_RESIDUAL` | damping of the residual (contact) spring, proportional to its stiffness [s] |
# | `DAMP_VLOW` | extra contact damping at very low speed [s] |
# | `BELT_MASS`, `BELT_IYY` | mass [kg] and spin inertia [kg m^2] of the belt (the ring) |
# | `VERTICAL_STIFFNESS` | overall vertical stiffness of the standing tire [N/m] |
# | `Q_RA1`, `Q_RA2` | square-root and linear terms of the contact-length law [-] |
# | `ELLIPS_*` | shape, spacing and search window of the enveloping cams [-, m] |

# %%
tire = RigidRingTire.example()
print(tire.describe())
keys = [
    ("FREQ_LONG", "Hz"), ("FREQ_WINDUP", "Hz"), ("DAMP_LONG", "-"), ("DAMP_WINDUP", "-"),
    ("DAMP_RESIDUAL", "s"), ("DAMP_VLOW", "s"), ("BELT_MASS", "kg"), ("BELT_IYY", "kg m^2"),
    ("VERTICAL_STIFFNESS", "N/m"), ("UNLOADED_RADIUS", "m"), ("Q_RA1", "-"), ("Q_RA2", "-"),
    ("ELLIPS_SHIFT", "-"), ("ELLIPS_LENGTH", "-"), ("ELLIPS_HEIGHT", "-"),
    ("ELLIPS_ORDER", "-"), ("ELLIPS_MAX_STEP", "m"),
]  # fmt: skip
parameter_table = pd.DataFrame(
    [(key, tire.parameters[key], unit) for key, unit in keys], columns=["key", "value", "unit"]
)
print(parameter_table.to_string(index=False))

# %% [markdown]
# The ring is a rigid belt of mass $m_b$ and inertia $I_b$ held to the rim by sidewall springs
# and dampers, and pressed onto the road through a *residual* spring that stands for the tread
# and the local deformation at the contact. The springs follow from the frequencies (see
# `tiremodels/rigidring/parameters.py`):
#
# $$c_{bx} = c_{bz} = m_b (2\pi f_\text{long})^2, \qquad
#   k_{bx} = k_{bz} = 2\,\zeta_\text{long}\, m_b (2\pi f_\text{long}),$$
# $$c_{b\theta} = I_b (2\pi f_\text{windup})^2, \qquad
#   k_{b\theta} = 2\,\zeta_\text{windup}\, I_b (2\pi f_\text{windup}),$$
# $$\frac{1}{C_z} = \frac{1}{c_{bz}} + \frac{1}{c_{rz}}, \qquad k_{rz} = d_r\, c_{rz}.$$
#
# The sidewall spring and the residual spring act in series, so the residual stiffness
# $c_{rz}$ is whatever makes the series pair equal the measured `VERTICAL_STIFFNESS` $C_z$.
# `rim_inertia` (1 kg m^2) and `axle_mass` are not in a `.tir` file; they are this project's
# defaults and can be changed with `with_parameters`.

# %%
constants = tire.constants()
units = {
    "belt_mass": "kg", "belt_inertia": "kg m^2", "rim_inertia": "kg m^2", "axle_mass": "kg",
    "c_bx": "N/m", "k_bx": "N s/m", "c_bz": "N/m", "k_bz": "N s/m", "c_bt": "N m/rad",
    "k_bt": "N m s/rad", "c_rz": "N/m", "k_rz": "N s/m", "vertical_stiffness": "N/m",
}  # fmt: skip
constant_table = pd.DataFrame(
    [(name, value, units[name]) for name, value in constants.as_dict().items()],
    columns=["constant", "value", "unit"],
)
print(constant_table.to_string(index=False, float_format="{:.4g}".format))
p = tire.parameters
check = p["BELT_MASS"] * (2 * np.pi * p["FREQ_LONG"]) ** 2
print(f"\nby hand: m_b (2 pi f_long)^2 = {check:.4g} N/m (c_bz above: {constants.c_bz:.4g} N/m)")
series = 1.0 / (1.0 / constants.c_bz + 1.0 / constants.c_rz)
print(f"sidewall and residual springs in series: {series:.6g} N/m = VERTICAL_STIFFNESS")

# %% [markdown]
# ## 2. Static press on a flat plate
#
# `StaticLoad` presses the standing tire onto a flat road at a series of loads. The ring has no
# tread elements and no pressure distribution: the contact length comes from the MF law
# $a = R_0 (Q_{RA2}\,\rho/R_0 + Q_{RA1}\sqrt{\rho/R_0})$ in the deflection $\rho$.

# %%
loads = tuple(np.linspace(250.0, 8000.0, STATIC_POINTS))
static = tire.run(StaticLoad(loads=loads)).curve
fit = np.polyfit(static["deflection"], static["Fz"], 1)[0]
print(f"slope of Fz over deflection: {fit:.6g} N/m;  VERTICAL_STIFFNESS: {p['VERTICAL_STIFFNESS']}")
deflection_at_load = LOAD / tire.vertical_stiffness
half_length = tire.contact_half_length(deflection_at_load)
print(
    f"at {LOAD:.0f} N: deflection {deflection_at_load * 1e3:.1f} mm, "
    f"contact length {2 * half_length * 1e3:.1f} mm"
)

fig, (ax_force, ax_length) = plt.subplots(1, 2, figsize=(10, 3.8))
ax_force.plot(static["deflection"] * 1e3, static["Fz"] / 1e3, "o-", ms=3)
ax_force.plot(deflection_at_load * 1e3, LOAD / 1e3, "s", color="C3", label=f"{LOAD:.0f} N")
ax_force.set(xlabel="vertical deflection [mm]", ylabel="vertical force Fz [kN]")
ax_force.set_title(f"Load-deflection: straight, slope C_z = {fit / 1e3:.1f} kN/m")
ax_force.legend()
ax_length.plot(static["deflection"] * 1e3, static["contact_length"] * 1e3, "o-", ms=3)
ax_length.plot(deflection_at_load * 1e3, 2 * half_length * 1e3, "s", color="C3")
ax_length.set(xlabel="vertical deflection [mm]", ylabel="contact length 2a [mm]")
ax_length.set_title("Contact length (MF law in Q_RA1, Q_RA2)")
fig.suptitle("Static press of the 205/60 R15 rigid ring on a flat plate")
fig.tight_layout()
save(fig, "static")

# %% [markdown]
# The force grows linearly with deflection and the slope is exactly `VERTICAL_STIFFNESS`: by
# construction, the sidewall and residual springs in series reproduce it (this tire's file has
# no pressure change, so the `PFZ1` pressure term is inactive). A real tire stiffens a little
# with deflection; the ring does not. The contact length grows like $\sqrt{\rho}$ at small
# deflection (the `Q_RA1` term) and more linearly later (`Q_RA2`). At 4000 N the tire deflects
# about 19 mm and the contact is about 132 mm long, more than twice the length of the cleat.

# %% [markdown]
# ## 3. Enveloping: the road the ring actually feels
#
# A tire does not follow a short obstacle point by point: its tread wraps around it. SWIFT
# models this with two elliptical *cams* (more precisely super-ellipses
# $(|x|/a_e)^{c_e} + (|z|/b_e)^{c_e} = 1$, $a_e$ = `ELLIPS_LENGTH` $R_0$, $b_e$ = `ELLIPS_HEIGHT`
# $R_0$, $c_e$ = `ELLIPS_ORDER`) that slide over the road at $\pm$`ELLIPS_SHIFT`$\,a$ behind and
# ahead of the wheel centre. Each cam rests on the highest point it touches; the ring then
# rides on the *effective road*: height $w = (h_\text{front} + h_\text{rear})/2$ and slope
# $\tan\beta_y = (h_\text{front} - h_\text{rear})/l_s$, with $l_s$ the tandem base.

# %%
cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
cams = tire.cams()
x = np.arange(0.75, 1.32, ROAD_STEP)
effective = cams.effective_road(cleat, x, half_length).to_frame()
base = float(cams.tandem_base(half_length))
print(f"contact half length a = {half_length * 1e3:.1f} mm, tandem base l_s = {base * 1e3:.1f} mm")
print(f"cam semi-axes a_e = {cams.cam.semi_length:.3f} m, b_e = {cams.cam.semi_height:.3f} m")
print(f"search window +/- {cams.search_window * 1e3:.0f} mm around each cam")
felt = effective["x"][effective["w"] > 1e-6]
print(
    f"cleat: 10.0 mm high, {(cleat.end - cleat.start) * 1e3:.0f} mm long at the base; "
    f"effective road: {effective['w'].max() * 1e3:.2f} mm high, "
    f"{(felt.max() - felt.min()) * 1e3:.0f} mm long; "
    f"beta_y up to {np.degrees(effective['beta_y'].abs().max()):.1f} deg"
)

fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), height_ratios=[1.1, 1, 0.8])
# (a) the cams resting on the cleat at one wheel position
wheel = 1.06
offsets = cams.cam_offsets(half_length)[:, 0]
heights = cams.cam_heights(cleat, [wheel], half_length)[:, 0]
ax = axes[0]
road_x = np.linspace(0.85, 1.25, 800)
ax.fill_between(road_x, cleat.height(road_x) * 1e3, color="0.8", label="cleat")
cam_names = ("rear", "front")
for index, (offset, height, name) in enumerate(zip(offsets, heights, cam_names, strict=True)):
    s = np.linspace(-0.2, 0.2, 400)
    ax.plot(wheel + offset + s, (height + cams.cam.lift(s)) * 1e3, color=f"C{index}",
            label=f"{name} cam contour, resting at {height * 1e3:.1f} mm")  # fmt: skip
ax.axvline(wheel, color="k", lw=0.8, ls=":", label="wheel centre")
ax.set(xlim=(x[0], x[-1]), ylim=(-2, 30), xlabel="road position x [m]", ylabel="height [mm]")
ax.set_title(f"(a) The lower contours of the two cams, wheel centre at x = {wheel:.2f} m")
ax.legend(loc="upper left", fontsize=8)
# (b) heights as the wheel centre moves
ax = axes[1]
ax.fill_between(x, cleat.height(x) * 1e3, color="0.8", label="cleat z_r(x)")
ax.plot(x, effective["cam_1"] * 1e3, color="C0", lw=1, label="rear cam height")
ax.plot(x, effective["cam_2"] * 1e3, color="C1", lw=1, label="front cam height")
ax.plot(x, effective["w"] * 1e3, color="k", lw=2, label="effective height w")
ax.set(xlabel="wheel-centre position x [m]", ylabel="height [mm]")
ax.set_title("(b) Cam heights and the effective road height")
ax.legend(loc="upper right", fontsize=8)
# (c) the effective slope
ax = axes[2]
ax.plot(x, np.degrees(effective["beta_y"]), color="C2")
ax.axhline(0.0, color="k", lw=0.6)
ax.set(xlabel="wheel-centre position x [m]", ylabel="beta_y [deg]")
ax.set_title("(c) Effective road slope (> 0: rising ahead)")
fig.suptitle("Tandem elliptical cam enveloping of the 10 mm trapezoid cleat", y=1.0)
fig.tight_layout()
save(fig, "enveloping")

# %% [markdown]
# Each cam is a grey-scale dilation of the road: it feels the cleat as soon as its contour
# touches the cleat's top corner, about 65 mm ahead of the cam centre for a 10 mm obstacle, and
# keeps feeling it until that corner is 65 mm behind. So each cam height is a smooth bump about
# 0.18 m long that reaches the full 10 mm. The two cams are $l_s \approx 110$ mm apart and meet
# the cleat one after the other; the effective height is their mean, so it is 5 mm while only one
# cam is on the cleat and peaks at about 7 mm when both touch it, and $w$ is about 0.29 m long:
# the cams act as a geometric low-pass filter, and a short obstacle is felt as a long, gentle
# swell, as a real tread wraps around it. An obstacle much longer
# than the contact patch would be felt at its full height. The slope $\beta_y$ is positive
# while the front cam climbs ahead of the rear one and negative while the rear cam comes down.
# It is this tilt of the effective plane, not any friction, that produces most of the
# longitudinal force at low speed (section 5).

# %% [markdown]
# ## 4. Vibration modes of the loaded, standing tire
#
# `Modal` linearises the ring about its static state on a flat road (axle held) and returns
# the undamped natural frequencies $|\lambda|/2\pi$, the damping ratios and a label from
# where the mode's kinetic energy sits. The rim is left free to turn (`rim="free"`), as in the
# road runs below; the default `rim="fixed"` clamps it, the condition of the `.tir`
# frequencies.

# %%
modes = tire.run(Modal(load=LOAD, rim="free")).modes
print("standing, 4000 N:")
print(modes.to_string(index=False, float_format="{:.3f}".format))
high_speed = 60.0 / 3.6
modes_rolling = tire.run(Modal(load=LOAD, speed=high_speed, rim="free")).modes
print("\nrolling at 60 km/h, 4000 N:")
print(modes_rolling.to_string(index=False, float_format="{:.3f}".format))

# %% [markdown]
# * **Vertical** (about 82 Hz): the belt bounces on the sidewall spring and the residual spring
#   in parallel, $f \approx \sqrt{(c_{bz} + c_{rz})/m_b}/2\pi$; it is the same standing and
#   rolling.
# * **In-phase rotation** (about 28 Hz): belt and rim turn together against the road through the
#   tread (the contact acts as a spring $K_x/\sigma$ at standstill and as a damper when
#   rolling), with the sidewall barely twisted. It depends on the rim inertia, a parameter of
#   the wheel, not of the tire file.
# * **Fore-aft** (75-80 Hz): the belt moving fore-aft against the rim. The contact couples it
#   to the belt's rotation: standing, the belt cannot slide on the road, so the mode is a mix of
#   translation and rotation (about 75 Hz); rolling, the slip relaxes, and it moves towards
#   `FREQ_LONG` (about 80 Hz). The label names the motion that holds most of the mode's
#   kinetic energy.
# * **Wind-up** (about 125-135 Hz): the belt twisting against the rim with the contact spring
#   holding it; this is above the range in which the rigid ring is meant to be used.
#
# The modal frequencies are not the `.tir` frequencies: `FREQ_LONG` and `FREQ_WINDUP` describe
# the ring on a rim held still and *off the road*; the contact adds stiffness.

# %% [markdown]
# ## 5. Low speed (1.12 km/h): quasi-static enveloping
#
# `RoadRun` first sets the tire statically at 4000 N, then locks the axle height (as on a drum
# rig with a fixed axle) and rolls at constant speed from x = 0.6 m over the cleat at x = 1 m.
# `Fz` and `Fx` are the forces on the axle (the sidewall forces); the contact normal force is the
# force in the residual spring.

# %%
low_speed = 1.12 / 3.6
low_rig = RoadRun(
    road=cleat, speed=low_speed, load=LOAD, start=0.6, distance=0.9, sample_rate=LOW_SPEED_RATE
)
low = tire.run(low_rig).timeseries
# the part of Fx explained by the tilt of the effective plane: -F_n sin(beta_y)
tilt = -low["contact_normal_force"] * np.sin(low["effective_slope"])
print(
    f"Fz: {low['Fz'].min():.0f} .. {low['Fz'].max():.0f} N; "
    f"Fx: {low['Fx'].min():.0f} .. {low['Fx'].max():.0f} N"
)
print(f"steady rolling before the cleat: Fx = {low['Fx'].iloc[0]:.1f} N")
print(
    f"quasi-static check: max Fz - 4000 = {low['Fz'].max() - LOAD:.0f} N, "
    f"C_z * max(w) = {tire.vertical_stiffness * effective['w'].max():.0f} N"
)

fig, (ax_z, ax_x) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
ax_z.plot(low["x"], low["Fz"], label="axle Fz")
ax_z.plot(low["x"], low["contact_normal_force"], "--", label="contact normal force")
ax_z.set(ylabel="vertical force [N]")
ax_z.set_title("Low speed, 1.12 km/h, fixed axle, 4000 N: vertical force")
ax_x.plot(low["x"], low["Fx"], label="axle Fx")
ax_x.plot(low["x"], tilt, "--", label="-F_n sin(beta_y) (tilt of the effective plane)")
ax_x.axhline(0.0, color="k", lw=0.6)
ax_x.set(xlabel="wheel-centre position x [m]", ylabel="longitudinal force [N]")
ax_x.set_title("Longitudinal force (ISO-W: > 0 forward)")
for ax in (ax_z, ax_x):
    shade = ax.twinx()
    shade.fill_between(low["x"], cleat.height(low["x"]) * 1e3, color="0.85", zorder=0)
    shade.set(ylim=(0, 40), ylabel="cleat [mm]")
    shade.grid(False)
    ax.set_zorder(shade.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.legend(loc="upper left", fontsize=8)
fig.tight_layout()
save(fig, "low_speed")

# %% [markdown]
# At 1.12 km/h nothing vibrates: the ring is in equilibrium at every instant, and the curves are
# the enveloping of section 3 seen through the tire's stiffness. `Fz` rises by about
# $C_z\,w_\text{max}$ (about 1450 N for a 7 mm effective height), much less than the 2100 N
# a point follower would feel on a 10 mm obstacle. Axle and contact forces nearly coincide
# because no mass is being accelerated; the small gap on the plateaus is the tilt again: the
# axle feels $F_n \cos\beta_y$ (plus a little of the tangential force), not $F_n$.
#
# `Fx` is negative (rearward) while the tire climbs and positive while it descends. The contact
# force is normal to the *tilted* effective plane, so it has a horizontal component
# $-F_n \sin\beta_y$: the dashed curve, which is almost all of `Fx`. The small remainder is the
# longitudinal slip force and rolling resistance (the steady value before the cleat, printed
# above, is the small MF force at the slip the rolling ring settles to). Both forces start
# rising well before the wheel centre reaches the cleat at x = 1 m, because the front cam
# touches it first.

# %% [markdown]
# ## 6. High speed (60 km/h): the cleat as an impulse
#
# Same run at 60 km/h. The cleat now passes under the tire in a few milliseconds, so it acts
# like a hammer blow and the ring rings in its modes.

# %%
high_rig = RoadRun(
    road=cleat, speed=high_speed, load=LOAD, start=0.6, distance=1.6, sample_rate=2000.0
)
high = tire.run(high_rig).timeseries
# "after the cleat": once the effective road under the belt is flat again
left = high["x"][high["effective_height"].abs() > 1e-9].max()
after = high["x"] > left
sample_rate = high_rig.sample_rate
record = after.sum() / sample_rate
print(f"free vibration after x = {left:.3f} m: {after.sum()} samples, {record * 1e3:.0f} ms")


def spectrum_after(table: pd.DataFrame, column: str, mask: pd.Series) -> object:
    """Amplitude spectrum of a force after the cleat, about its steady rolling value.

    The response decays inside the record, so no window and no detrend (see
    ``tiremodels.signals.amplitude_spectrum``); zero padding only interpolates the curve.
    """
    signal = table[column][mask].to_numpy() - table[column].iloc[0]
    return amplitude_spectrum(signal, sample_rate, window="boxcar", detrend=None, pad_to=4096)


spectra = {column: spectrum_after(high, column, after) for column in ("Fz", "Fx")}
peaks = {
    "Fz (50-150 Hz)": find_peak(spectra["Fz"], 50.0, 150.0),
    "Fx (15-50 Hz)": find_peak(spectra["Fx"], 15.0, 50.0),
    "Fx (50-150 Hz)": find_peak(spectra["Fx"], 50.0, 150.0),
}
for name, peak in peaks.items():
    print(f"peak of {name}: {peak.frequency:.1f} Hz, amplitude {peak.amplitude:.1f} N")
print(f"frequency resolution of the record: 1/T = {1 / record:.0f} Hz")

fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), width_ratios=[1.1, 1])
t_ms = high["t"] * 1e3
for row, column in enumerate(("Fz", "Fx")):
    ax = axes[row, 0]
    ax.plot(t_ms, high[column], label=f"60 km/h, axle {column}")
    ax.plot(low["x"].sub(0.6) / high_speed * 1e3, low[column], "--", color="0.5",
            label="1.12 km/h (quasi-static), same position")  # fmt: skip
    ax.axvspan(t_ms[after].iloc[0], t_ms.iloc[-1], color="C2", alpha=0.08, label="analysed")
    ax.set(ylabel=f"{column} [N]")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[row, 1]
    spectrum = spectra[column]
    ax.plot(spectrum.frequency, spectrum.amplitude, color="k", lw=1.5, label=f"{column} spectrum")
    for index, mode in modes_rolling.iterrows():
        short = mode["label"]
        ax.axvline(mode["frequency"], color=f"C{index + 2}", lw=1.2, ls=":",
                   label=f"Modal: {short} {mode['frequency']:.0f} Hz")  # fmt: skip
    found = [peak for name, peak in peaks.items() if name.startswith(column)]
    ax.plot([peak.frequency for peak in found], [peak.amplitude for peak in found], "v",
            color="C3", label="find_peak")  # fmt: skip
    ax.set(xlim=(0, 200), ylabel=f"|{column}| amplitude [N]")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.95)
axes[0, 0].set_title("Forces at 60 km/h against time (fixed axle, 4000 N)")
axes[0, 1].set_title("Amplitude spectra after the cleat vs Modal (60 km/h)")
axes[1, 0].set(xlabel="time [ms]")
axes[1, 1].set(xlabel="frequency [Hz]")
fig.tight_layout()
save(fig, "high_speed")

comparison = pd.DataFrame(
    {
        "spectral peak [Hz]": [peaks["Fz (50-150 Hz)"].frequency,
                               peaks["Fx (50-150 Hz)"].frequency,
                               peaks["Fx (15-50 Hz)"].frequency],
        "Modal at 60 km/h [Hz]": [
            modes_rolling.loc[modes_rolling["label"] == label, "frequency"].iloc[0]
            for label in ("vertical", "fore-aft", "in-phase rotation")
        ],
    },
    index=["Fz: vertical", "Fx: fore-aft", "Fx: in-phase rotation"],
)  # fmt: skip
print(comparison.to_string(float_format="{:.1f}".format))

# %% [markdown]
# At 60 km/h the forces are no longer the quasi-static curves (dashed grey): the belt is thrown
# up and back by the cleat, the forces overshoot, and after the cleat the ring keeps vibrating
# while the damping dies the motion out. The spectra of the free vibration show:
#
# * in `Fz` a peak near 81 Hz: the **vertical** belt mode of the Modal table;
# * in `Fx` a peak near 79 Hz: the **fore-aft** belt mode (near `FREQ_LONG`), and a lower,
#   broad peak in the 25-35 Hz range: the **in-phase rotation** mode (28 Hz in the Modal table).
#
# Read the peaks with their resolution in mind: after the cleat only about 60 ms of record
# remain, so the spectrum is resolved to about 16 Hz, and the 28 Hz mode completes fewer than
# two cycles before it has decayed (its damping ratio is about 0.27 when rolling). The
# spectral peaks agree with the eigenvalues to about 1 Hz for the 80 Hz modes and to about
# 5 Hz for the rotation mode; a 4 m run (next cell) brings that one within about 1 Hz too.
# Two modes near 80 Hz cannot be told apart by `Fz` or `Fx` alone in so short a record;
# `Modal` separates them, a spectrum of a cleat run cannot.

# %%
longer = tire.run(
    RoadRun(road=cleat, speed=high_speed, load=LOAD, start=0.6, distance=4.0, sample_rate=2000.0)
).timeseries
longer_after = longer["x"] > left
for column, band in (("Fz", (50.0, 150.0)), ("Fx", (15.0, 50.0)), ("Fx", (50.0, 150.0))):
    peak = find_peak(spectrum_after(longer, column, longer_after), *band)
    print(f"4 m run, {column} peak in {band[0]:g}-{band[1]:g} Hz: {peak.frequency:.1f} Hz")

# %% [markdown]
# ## 7. Turning one knob: `FREQ_LONG` and the number of cams
#
# `with_parameters` returns a new tire and leaves the old one as it was. Two changes, each
# where it shows:
#
# * `FREQ_LONG = 90 Hz` (from 76.6 Hz) stiffens the sidewall; $c_{rz}$ is recomputed so that
#   `VERTICAL_STIFFNESS` stays the same, so the static press does not change. The 60 km/h run
#   shows the difference.
# * `cam_count = 3` adds a third cam in the middle of the tandem (this project's 2-D reading of
#   the paper's "No. of Cams" factor); it changes the enveloping and so the low-speed run.

# %%
stiffer = tire.with_parameters(FREQ_LONG=90.0)
stiffer_modes = stiffer.run(Modal(load=LOAD, speed=high_speed, rim="free")).modes
print("Modal at 60 km/h with FREQ_LONG = 90 Hz:")
print(stiffer_modes.to_string(index=False, float_format="{:.3f}".format))
stiffer_high = stiffer.run(high_rig).timeseries
stiffer_peak = find_peak(spectrum_after(stiffer_high, "Fz", after), 50.0, 150.0)
print(
    f"Fz peak after the cleat: {peaks['Fz (50-150 Hz)'].frequency:.1f} Hz -> "
    f"{stiffer_peak.frequency:.1f} Hz"
)
three = tire.with_parameters(cam_count=3.0)
three_low = three.run(low_rig).timeseries
print(
    f"low speed, 3 cams: Fz max {three_low['Fz'].max():.0f} N (2 cams: {low['Fz'].max():.0f} N), "
    f"Fx {three_low['Fx'].min():.0f} .. {three_low['Fx'].max():.0f} N "
    f"(2 cams: {low['Fx'].min():.0f} .. {low['Fx'].max():.0f} N)"
)

fig, axes = plt.subplots(2, 2, figsize=(11, 6.5))
ax = axes[0, 0]
ax.plot(t_ms, high["Fz"], label="FREQ_LONG = 76.6 Hz (file)")
ax.plot(t_ms, stiffer_high["Fz"], "--", label="FREQ_LONG = 90 Hz")
ax.set(xlabel="time [ms]", ylabel="Fz [N]", title="60 km/h: axle Fz")
ax.legend(fontsize=8)
ax = axes[0, 1]
ax.plot(spectra["Fz"].frequency, spectra["Fz"].amplitude, label="FREQ_LONG = 76.6 Hz (file)")
stiffer_spectrum = spectrum_after(stiffer_high, "Fz", after)
ax.plot(stiffer_spectrum.frequency, stiffer_spectrum.amplitude, "--", label="FREQ_LONG = 90 Hz")
ax.set(xlim=(0, 200), xlabel="frequency [Hz]", ylabel="|Fz| amplitude [N]",
       title="60 km/h: spectrum of Fz after the cleat")  # fmt: skip
ax.legend(fontsize=8)
for column, ax in zip(("Fz", "Fx"), axes[1], strict=True):
    ax.plot(low["x"], low[column], label="2 cams (classic tandem)")
    ax.plot(three_low["x"], three_low[column], "--", label="3 cams")
    ax.set(xlabel="wheel-centre position x [m]", ylabel=f"{column} [N]",
           title=f"1.12 km/h: axle {column}")  # fmt: skip
    ax.legend(fontsize=8)
fig.suptitle("Effect of one parameter change")
fig.tight_layout()
save(fig, "parameter_change")

# %% [markdown]
# With a stiffer sidewall the belt modes move up (the vertical one to about 94 Hz, as
# $\sqrt{(c_{bz} + c_{rz})/m_b}$ predicts; the fore-aft and wind-up motions mix differently and
# the labels of the two others change), so the ringing after the cleat is faster and stronger,
# and its spectral peak moves up with it. The static press and the low-speed run are
# unchanged: a quasi-static run sees only $C_z$.
#
# A third cam in the middle of the tandem feels the cleat while it is right under the wheel
# centre: it fills in the two 5 mm plateaus of the two-cam effective road, which becomes a
# single, higher bump (about 8 mm instead of 7), so the low-speed Fz peak is higher and
# rounder. Fx hardly changes: the least-squares slope through three equally spaced cams is
# $(h_\text{front} - h_\text{rear})/l_s$, the same as with two, so only $F_n$ in
# $-F_n \sin\beta_y$ differs. This is the kind of change whose effect on
# the *correlation with a measured* contact force the Taguchi study in the source paper ranks.

# %% [markdown]
# ## 8. Two integrators: CVODES and RK4
#
# By default the ring is integrated with CVODES (an error-controlled BDF method from SUNDIALS,
# through CasADi): the reference. `with_solver(integrator="rk4")` switches to a fixed-step
# Runge-Kutta scheme built once with CasADi `mapaccum`, whose substep is chosen from the fastest
# eigenvalue of the ring so that it stays stable. For a DOE study with thousands of runs the
# cheaper one matters.

# %%
rk4 = tire.with_solver(integrator="rk4")


def best_time(model: RigidRingTire, rig: RoadRun) -> tuple[float, pd.DataFrame]:
    """Best wall time of a few repeats [s] (after one warm-up run) and the time series."""
    table = model.run(rig).timeseries
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        table = model.run(rig).timeseries
        times.append(time.perf_counter() - start)
    return min(times), table


rows = []
results = {}
for name, rig in (("1.12 km/h", low_rig), ("60 km/h", high_rig)):
    cvodes_time, cvodes_table = best_time(tire, rig)
    rk4_time, rk4_table = best_time(rk4, rig)
    results[name] = (cvodes_table, rk4_table)
    rows.append(
        {
            "run": name,
            "CVODES [ms]": cvodes_time * 1e3,
            "RK4 [ms]": rk4_time * 1e3,
            "max |dFz| [N]": (cvodes_table["Fz"] - rk4_table["Fz"]).abs().max(),
            "max |dFx| [N]": (cvodes_table["Fx"] - rk4_table["Fx"]).abs().max(),
            "Fz range [N]": cvodes_table["Fz"].max() - cvodes_table["Fz"].min(),
        }
    )
solver_table = pd.DataFrame(rows)
print(solver_table.to_string(index=False, float_format="{:.3g}".format))

cvodes_table, rk4_table = results["60 km/h"]
fig, (ax_z, ax_x, ax_d) = plt.subplots(3, 1, figsize=(9, 8), sharex=True,
                                       height_ratios=[1, 1, 0.7])  # fmt: skip
t_ms = cvodes_table["t"] * 1e3
for ax, column in ((ax_z, "Fz"), (ax_x, "Fx")):
    ax.plot(t_ms, cvodes_table[column], lw=2.5, label="CVODES (reference)")
    ax.plot(t_ms, rk4_table[column], "--", color="C3", label="RK4")
    ax.set(ylabel=f"{column} [N]")
    ax.legend(loc="upper right", fontsize=8)
    ax_d.plot(t_ms, rk4_table[column] - cvodes_table[column], label=f"{column}: RK4 - CVODES")
ax_d.set(xlabel="time [ms]", ylabel="difference [N]")
ax_d.legend(loc="upper right", fontsize=8)
difference = (cvodes_table["Fz"] - rk4_table["Fz"]).abs().max()
ax_z.set_title(f"60 km/h: CVODES and RK4 (max |dFz| = {difference:.1f} N)")
fig.tight_layout()
save(fig, "solvers")

# %% [markdown]
# The two curves lie on top of each other: the largest difference is about 10 N at 60 km/h
# and about 5 N at low speed, well under 1 % of the force swing (see the table) and far below
# anything a cleat measurement resolves. The times are the best of a few runs, after a warm-up
# run that builds the CasADi functions; both are tens of milliseconds or less, and RK4 is about
# three times faster. CVODES remains the reference when a new road or a much
# stiffer parameter set is tried: RK4 refuses (with a message) a sample rate it cannot keep
# stable, but it does not control its error.
#
# ## What this model leaves out
#
# Keep the model's limits in view when reading its curves:
#
# * **2-D, in-plane only.** No lateral force, camber, or width effects; MF-Swift 3-D's parallel
#   tandems over the width (`ELLIPS_NWIDTH`) and its extra cams at the patch ends are not
#   modelled. A cleat oblique to the tire cannot be represented.
# * **A rigid belt.** The ring moves as a whole; flexible belt modes (the first in-plane bending
#   modes of a real tire lie around 100-200 Hz) and the air-cavity resonance (about 200 Hz for
#   a car tire) are absent. MF-Swift is meant for about 60-100 Hz and for road wavelengths above
#   about 0.2 m; a 10 mm cleat at 60 km/h is near that edge. The FE fidelity of this project
#   (`tiremodels.fetire`) has both belt flexibility and the cavity.
# * **A single-point contact.** The contact is one residual spring with an MF slip force and
#   first-order slip relaxation; there is no pressure distribution, no tread elements and no
#   contact-length change along the run: the effective road is computed once with the static
#   contact half-length.
# * **Interpretations of this project** where MF-Swift is not public: the load and speed
#   stiffening laws (`Q_BVX`, `Q_BVT`, zero for this tire), the low-speed contact damping
#   (`DAMP_VLOW`), the meaning of a third cam, and the rim inertia and axle mass, which are not in
#   the tire file. Each is listed in `docs/theory/rigid_ring.md`.
# * **A fixed axle at constant speed.** Drum-rig conditions; `RoadRun(axle="free")` lets the
#   axle move under a constant load, but there is no suspension or vehicle.

# %%
print("figures written:")
for name in sorted(os.listdir(".")):
    if name.startswith("tutorial_rigid_ring_") and name.endswith(".png"):
        print(" ", name)
