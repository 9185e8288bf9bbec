"""The paper's Figs. 4, 5, 6 and 10 (Dimig et al. 1999) from eft runs, as PNG files.

    python crates/eft-py/examples/paper_figures.py --out figures/ [--rate 4096] [--dpi 120]

- fig4_force_tracking.png: effective force command -m ag and the actuator force, no
  correction, for the 15, 30 and 90 gpm valves on a 2 s El Centro segment, in record time.
  Each panel gives the valve's force-loop pole a = (A/C12) Kv Kc CF, its normalised error
  and its lag: the 30 gpm valve tracks best because its force loop is the fastest.
- fig5_force_velocity.png: the force-velocity envelopes of the three valves (spool opening
  80 %) and the demand of the 2 s segment (f_cmd against the expected velocity), with the
  first exceedance (record time) marked, and the force limit A ps (299 kN; the actuator's
  nominal rating is 340 kN).
- fig6_no_correction.png: 90 gpm valve, 5 s segment, no correction: (a) force and its error,
  (b) displacement expected vs simulated and its error, (c) Fourier amplitudes (log) and
  the ratio |F/f_cmd| (log) with fn marked: the notch at fn.
- fig10_correction.png: the same with the velocity feedback correction: the paper's
  precorrected signal (expected velocity, linear law) and the best digital mode (measured
  velocity, linear law, prediction and feedforward). The error traces and the normalised
  errors show what the overlapping curves hide.

The numbers come from the functions ``fig4_data``, ``fig5_data``, ``fig6_data`` and
``fig10_data``; the ``plot_*`` functions only draw them. The specimen, actuator and
controller are eft's defaults (the paper's SDOF and 340 kN actuator, a digital controller
at 4096 Hz with one period of delay); the paper's own controller was analog. Plots use kN,
mm, s and Hz; everything inside is SI. Normalised errors are eft's: 100 std(y - y_target) /
std(y_target) %, population standard deviations over the whole run.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from typing import Any, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as ticker  # noqa: E402
import numpy as np  # noqa: E402

import eft  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]
VALVES = ("15gpm", "30gpm", "90gpm")
DPI = 120
GPM = 3.785411784e-3 / 60.0  # m^3/s per US gallon per minute
# Half-width of the band over which Fig. 6(c)'s ratio |F/f_cmd| is taken (Hz).
RATIO_HALF_BAND_HZ = 0.25


def config(valve: str = "90gpm", correction: str = "none", rate: Optional[float] = None,
           **controller: Any) -> eft.Config:
    """eft's default configuration with ``valve``, the controller's ``correction`` and, if
    given, the controller rate ``rate`` (Hz)."""
    cfg = eft.Config()
    cfg["valve.preset"] = valve
    cfg["controller.correction"] = correction
    if rate is not None:
        cfg["controller.rate_hz"] = float(rate)
    for k, v in controller.items():
        cfg[f"controller.{k}"] = v
    return cfg


def load_segment(path: Any, from_s: Optional[float] = None,
                 to_s: Optional[float] = None) -> tuple[eft.Record, float]:
    """The record segment ``from_s``..``to_s`` (its time re-based to 0, as eft runs it)
    and the record time of its first sample (s), to add to every time axis."""
    full = eft.Record.read(path)
    seg = eft.Record.read(path, from_s=from_s, to_s=to_s)
    if from_s is None:
        return seg, 0.0
    t = full.time
    i = int(np.searchsorted(t, from_s - 1e-9 * full.dt))
    return seg, float(t[i])


def force_loop_pole(cfg: eft.Config) -> float:
    """The force-loop pole a = (A / C12) Kv Kc CF (1/s) of ``cfg``'s actuator 0, from the
    configuration (docs/model.md): Kv = q_max = ks sqrt(ps / pd) unless a flow gain is set,
    Kc = Kd Gain1 / R (two-stage) or Gain1 Gain2 (Kd/R) / (1 + Gain2 (Kd/R) / Ksp)
    (three-stage)."""
    area, c12 = cfg["actuator.area_m2"], cfg["actuator.compressibility_m5_per_n"]
    ps, pd = cfg["actuator.supply_pressure_pa"], cfg["valve.rating_drop_pa"]
    kv = cfg["valve.flow_gain_m3_per_s"] or cfg["valve.rated_flow_gpm"] * GPM * np.sqrt(ps / pd)
    kd_r = cfg["valve.kd_per_a"] / cfg["valve.r_ohm"]
    if cfg["valve.stages"] == "two":
        kc = kd_r * cfg["valve.gain1"]
    else:
        g2 = cfg["valve.gain2"]
        kc = cfg["valve.gain1"] * g2 * kd_r / (1.0 + g2 * kd_r / cfg["valve.ksp_per_v"])
    return area / c12 * kv * kc * cfg["controller.cf_v_per_n"]


def hydraulic_stiffness(cfg: eft.Config) -> float:
    """kh = A^2 / C12 (N/m)."""
    return cfg["actuator.area_m2"] ** 2 / cfg["actuator.compressibility_m5_per_n"]


def model_ratio(cfg: eft.Config, f_hz: np.ndarray, mode: str = "none") -> np.ndarray:
    """|F/f_cmd| of the linearised analog SDOF loop (docs/model.md, eqs. 7-10), with
    Z = m s^2 + c s + k and G = s / Z the specimen's velocity per force:

    - ``"none"``, no correction: a Z / ((s + a) Z + kh s), a zero at the structure's poles;
    - ``"precorrected"``, the correction from the expected velocity G f_cmd instead of the
      measured G F: s F = (a + kh G)(f_cmd - F), so (a Z + kh s) / ((s + a) Z + kh s),
      1 at fn, below 1 under fn and above 1 over it;
    - ``"measured"``, a perfect correction from the measured velocity: a / (s + a).
    """
    a = force_loop_pole(cfg)
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    if mode == "measured":
        return np.abs(a / (s + a))
    (m,), (k,), (c,) = (cfg["specimen.masses_kg"], cfg["specimen.story_stiffness_n_per_m"],
                        cfg["specimen.story_damping_n_s_per_m"])
    z = m * s**2 + c * s + k
    kh_s = hydraulic_stiffness(cfg) * s
    num = {"none": a * z, "precorrected": a * z + kh_s}[mode]
    return np.abs(num / ((s + a) * z + kh_s))


def normalised_error(measured: np.ndarray, target: np.ndarray) -> float:
    """eft's normalised error 100 std(measured - target) / std(target) (%)."""
    return float(100.0 * np.std(measured - target) / np.std(target))


def fourier_amplitude(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and Fourier amplitude |Y(f)| (signal units times s) of ``y``."""
    return np.fft.rfftfreq(len(y), dt), np.abs(np.fft.rfft(y)) * dt


def band_ratio(measured: np.ndarray, target: np.ndarray, dt: float, f_lo: float,
               f_hi: float) -> float:
    """sqrt(sum |M_k|^2 / sum |T_k|^2) over the DFT bins with f_lo <= f_k <= f_hi (no
    window, DC excluded) of the signals zero-padded to the next power of two: eft's
    ``fourier_ratio_near_fn`` for f_lo, f_hi = 0.9, 1.1 fn."""
    n = 1 << (len(target) - 1).bit_length()
    f = np.fft.rfftfreq(n, dt)
    sel = (f >= f_lo) & (f <= f_hi) & (f > 0)
    pm = np.abs(np.fft.rfft(measured, n)[sel]) ** 2
    pt = np.abs(np.fft.rfft(target, n)[sel]) ** 2
    return float(np.sqrt(pm.sum() / pt.sum()))


def banded_ratio(measured: np.ndarray, target: np.ndarray, dt: float,
                 half_band_hz: float = RATIO_HALF_BAND_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and the Fourier amplitude ratio |M/T| smoothed over a band: at each
    bin k, sqrt(sum |M_j|^2 / sum |T_j|^2) over the bins j within ``half_band_hz`` of k
    (``band_ratio`` centred on every bin). A bin-by-bin ratio is useless where the
    command's own spectrum has near-zeros; the band average is not. NaN where the
    command's band power is below 1e-6 of its largest."""
    f = np.fft.rfftfreq(len(target), dt)
    df = f[1] - f[0]
    h = max(1, int(round(half_band_hz / df)))
    kernel = np.ones(2 * h + 1)
    pm = np.convolve(np.abs(np.fft.rfft(measured)) ** 2, kernel, mode="same")
    pt = np.convolve(np.abs(np.fft.rfft(target)) ** 2, kernel, mode="same")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(pt > 1e-6 * pt.max(), np.sqrt(pm / pt), np.nan)
    return f, ratio


# ---------------------------------------------------------------------------- Fig. 4


def fig4_data(record: eft.Record, t0: float = 0.0, rate: Optional[float] = None) -> dict[str, Any]:
    """Fig. 4's numbers: no correction, each valve on ``record`` (whose first sample is at
    record time ``t0``). ``time`` is record time; per valve the force, eft's force
    normalised error (%) and delay (ms), the peak spool opening and the force-loop pole
    a (1/s); ``best`` is the valve with the smallest error."""
    out: dict[str, Any] = {"valves": {}}
    for valve in VALVES:
        cfg = config(valve, rate=rate)
        res = eft.run(record, cfg)
        m = res.metrics
        out["time"] = res.time + t0
        out["force_cmd"] = res["force_cmd"]
        out["natural_frequency_hz"] = res.summary["natural_frequency_hz"]
        stiffness = cfg["specimen.story_stiffness_n_per_m"][0]
        a = force_loop_pole(cfg)
        out["valves"][valve] = {
            "force": res["force"],
            "error_pct": m["force_normalised_error_pct"],
            "delay_ms": m["force_delay_ms"],
            "peak_spool": m["peak_spool"],
            "pole_per_s": a,
            # Below fn the oil column (kh) and the specimen's spring (k) are in series: the
            # loop is a lag of time constant (1 + kh/k) / a.
            "low_freq_time_constant_ms": 1e3 * (1.0 + hydraulic_stiffness(cfg) / stiffness) / a,
        }
    out["best"] = min(out["valves"], key=lambda v: out["valves"][v]["error_pct"])
    out["fastest"] = max(out["valves"], key=lambda v: out["valves"][v]["pole_per_s"])
    return out


def plot_fig4(d: dict[str, Any], label: str) -> Any:
    """Fig. 4 from ``fig4_data``."""
    fig, axes = plt.subplots(len(VALVES), 1, figsize=(9, 8), sharex=True, layout="constrained")
    t = d["time"]
    for ax, valve in zip(axes, VALVES):
        v = d["valves"][valve]
        ax.plot(t, d["force_cmd"] / 1e3, "k-", lw=1.2, label="command $-m\\ddot{x}_g$")
        ax.plot(t, v["force"] / 1e3, "C3--", lw=1.2, label="actuator force $F$, no correction")
        ax.set_title(f"{valve}: force-loop pole a = {v['pole_per_s']:.0f} /s, normalised error "
                     f"{v['error_pct']:.0f} %, lag {v['delay_ms']:.0f} ms, peak spool "
                     f"{v['peak_spool']:.2f}", fontsize=9.5)
        ax.set_ylabel("force (kN)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("record time (s)")
    axes[-1].set_xlim(t[0], t[-1])
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=9)
    best = d["valves"][d["best"]]
    others = ", ".join(f"{n} {d['valves'][n]['pole_per_s']:.0f} /s" for n in VALVES if n != d["best"])
    fig.suptitle(f"Fig. 4: effective force command and actuator force, no correction, {label}\n"
                 f"{d['best']} tracks best: its force loop is the fastest, a = (A/C12)·Kv·Kc·CF = "
                 f"{best['pole_per_s']:.0f} /s ({others});\nno valve is flow-limited here "
                 f"(peak spool opening {max(v['peak_spool'] for v in d['valves'].values()):.2f} at most)",
                 fontsize=10.5)
    return fig


def fig4(record: eft.Record, label: str, out: pathlib.Path, t0: float = 0.0,
         rate: Optional[float] = None, dpi: int = DPI) -> pathlib.Path:
    """Force command vs actuator force, no correction, one panel per valve."""
    d = fig4_data(record, t0, rate)
    for valve in VALVES:
        v = d["valves"][valve]
        print(f"fig4 {valve}: a = {v['pole_per_s']:.0f} /s, force normalised error "
              f"{v['error_pct']:.2f} %, delay {v['delay_ms']:.1f} ms, peak spool {v['peak_spool']:.3f}")
    return save(plot_fig4(d, label), out / "fig4_force_tracking.png", dpi)


# ---------------------------------------------------------------------------- Fig. 5


def fig5_data(record: eft.Record, t0: float = 0.0, rate: Optional[float] = None) -> dict[str, Any]:
    """Fig. 5's numbers: ``eft.envelope`` of the three valves (alpha = 0.8) on ``record``
    and its demand (f_cmd against the expected velocity). ``exceedance_s`` is each valve's
    first exceedance in record time (None when adequate), ``exceedance_point`` the demand
    (v, F) there; ``limit_n`` the force limit A ps; ``nominal_rating_n`` the actuator's
    nominal 340 kN."""
    cfg = config(rate=rate)
    rep = eft.envelope(record, cfg, valves=list(VALVES), alpha=0.8)
    res = eft.run(record, cfg)
    time = res.time + t0
    v_exp, f_cmd = res["v_expected"], res["force_cmd"]
    exceed, point = {}, {}
    for v in rep["valves"]:
        t = v["first_exceedance_s"]
        exceed[v["name"]] = None if t is None else t + t0
        if t is not None:
            point[v["name"]] = (float(np.interp(t + t0, time, v_exp)), float(np.interp(t + t0, time, f_cmd)))
    return {
        "envelope": rep, "time": time, "v_expected": v_exp, "force_cmd": f_cmd,
        "exceedance_s": exceed, "exceedance_point": point,
        "limit_n": rep["f_max_n"], "area_m2": rep["area_m2"],
        "supply_pressure_pa": rep["supply_pressure_pa"], "nominal_rating_n": 340e3,
    }


def plot_fig5(d: dict[str, Any], label: str) -> Any:
    """Fig. 5 from ``fig5_data``: (a) whole, (b) near the demand."""
    rep = d["envelope"]
    limit_kn = d["limit_n"] / 1e3
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.4), layout="constrained")
    for ax in axes:
        for i, v in enumerate(rep["valves"]):
            # Eq. (5): sgn(v) F <= fmax (1 - v^2 / (alpha vmax)^2) and |F| <= fmax; the
            # boundary runs along each parabola from F = +-fmax to F = -+fmax.
            fmax, usable = v["f_max_n"], v["usable_velocity_m_per_s"]
            f = np.linspace(fmax, -fmax, 201)
            vel = usable * np.sqrt(1 - f / fmax)
            t = d["exceedance_s"][v["name"]]
            status = "adequate" if t is None else f"first exceeded at {t:.2f} s (x)"
            legend = f"{v['name']} envelope ($\\alpha$ = 0.8): {status}"
            ax.plot(vel * 1e3, f / 1e3, color=f"C{i}", lw=1.5, label=legend)
            ax.plot(-vel * 1e3, -f / 1e3, color=f"C{i}", lw=1.5)
            if t is not None:
                pv, pf = d["exceedance_point"][v["name"]]
                ax.plot(pv * 1e3, pf / 1e3, "x", color=f"C{i}", ms=11, mew=2.5, zorder=5)
        ax.axhline(limit_kn, color="0.4", lw=0.8, ls="--", gid="force-limit")
        ax.axhline(-limit_kn, color="0.4", lw=0.8, ls="--", gid="force-limit",
                   label=f"force limit $\\pm A p_s$ = $\\pm${limit_kn:.0f} kN")
        ax.plot(d["v_expected"] * 1e3, d["force_cmd"] / 1e3, "k-", lw=0.8,
                label="demand: $-m\\ddot{x}_g$ vs expected velocity")
        ax.set_xlabel("actuator velocity (mm/s)")
        ax.set_ylabel("actuator force (kN)")
        ax.grid(alpha=0.3)
    axes[0].set_title("(a) envelopes")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=9)
    peak_f = np.max(np.abs(d["force_cmd"]))
    peak_v = np.max(np.abs(d["v_expected"]))
    axes[1].set(xlim=(-2.2 * peak_v * 1e3, 2.2 * peak_v * 1e3), ylim=(-3 * peak_f / 1e3, 3 * peak_f / 1e3),
                title="(b) near the demand")
    fig.suptitle(f"Fig. 5: force-velocity requirement, {label} (times in record time)\n"
                 f"actuator rated {d['nominal_rating_n'] / 1e3:.0f} kN (nominal); force limit "
                 f"$A p_s$ = {d['area_m2']:.4f} m² × {d['supply_pressure_pa'] / 1e6:.1f} MPa = "
                 f"{limit_kn:.0f} kN", fontsize=11)
    return fig


def fig5(record: eft.Record, label: str, out: pathlib.Path, t0: float = 0.0,
         rate: Optional[float] = None, dpi: int = DPI) -> pathlib.Path:
    """Force-velocity envelopes of the valves and the demand of ``record``."""
    d = fig5_data(record, t0, rate)
    for name, t in d["exceedance_s"].items():
        print(f"fig5 {name}: " + ("adequate" if t is None else f"first exceeded at {t:.3f} s (record time)"))
    print(f"fig5 force limit A ps = {d['limit_n'] / 1e3:.1f} kN (nominal rating 340 kN)")
    return save(plot_fig5(d, label), out / "fig5_force_velocity.png", dpi)


# ---------------------------------------------------------------------- Figs. 6 and 10


def response_data(runs: Sequence[tuple[str, eft.RunResult]], t0: float = 0.0) -> dict[str, Any]:
    """The numbers of Figs. 6 and 10: target signals, and per run its force, displacement,
    their errors, eft's normalised errors and the banded ratio |F/f_cmd|."""
    ref = runs[0][1]
    dt = ref.dt
    f_amp, cmd_amp = fourier_amplitude(ref["force_cmd"], dt)
    fn = ref.summary["natural_frequency_hz"]
    out: dict[str, Any] = {
        "time": ref.time + t0, "dt": dt, "force_cmd": ref["force_cmd"], "x_expected": ref["x_expected"],
        "natural_frequency_hz": fn, "freq_hz": f_amp, "force_cmd_amplitude": cmd_amp, "runs": {},
    }
    for name, res in runs:
        force, x = res["force"], res["x"]
        f, ratio = banded_ratio(force, res["force_cmd"], dt)
        m = res.metrics
        out["runs"][name] = {
            "config": res.config,
            "force": force, "x": x,
            "force_error": force - res["force_cmd"], "x_error": x - res["x_expected"],
            "force_error_pct": m["force_normalised_error_pct"],
            "displacement_error_pct": m["displacement_normalised_error_pct"],
            "force_amplitude": fourier_amplitude(force, dt)[1],
            "ratio_freq_hz": f, "ratio": ratio,
            "ratio_at_fn": float(np.interp(fn, f, ratio)),
            "fourier_ratio_near_fn": m["fourier_ratio_near_fn"],
        }
    return out


def fig6_data(record: eft.Record, t0: float = 0.0, rate: Optional[float] = None) -> dict[str, Any]:
    """Fig. 6: 90 gpm, no correction."""
    d = response_data([("no correction", eft.run(record, config("90gpm", "none", rate=rate)))], t0)
    d["model"] = "none"
    return d


def fig10_data(record: eft.Record, t0: float = 0.0, rate: Optional[float] = None) -> dict[str, Any]:
    """Fig. 10: 90 gpm with the linear velocity feedback correction, precorrected (the
    paper's) and measured velocity with prediction and feedforward (the best digital mode)."""
    pre = eft.run(record, config("90gpm", "linear", rate=rate, velocity_source="precorrected"))
    best = eft.run(record, config("90gpm", "linear", rate=rate, prediction=True, feedforward=True))
    d = response_data([("precorrected", pre), ("measured v + prediction + feedforward", best)], t0)
    d["model"] = "precorrected"
    return d


def plot_response(d: dict[str, Any], title: str) -> Any:
    """Figs. 6 and 10 from ``response_data``: (a) force and its error, (b) displacement and
    its error, (c) Fourier amplitudes and the banded ratio |F/f_cmd|, both on log axes."""
    fig = plt.figure(figsize=(10, 12.5), layout="constrained")
    grid = fig.add_gridspec(5, 2, height_ratios=[1.2, 0.8, 1.2, 0.8, 1.3])
    a, ae = fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, :])
    b, be = fig.add_subplot(grid[2, :], sharex=a), fig.add_subplot(grid[3, :], sharex=a)
    ae.sharex(a)
    c, r = fig.add_subplot(grid[4, 0]), fig.add_subplot(grid[4, 1])
    t, fn = d["time"], d["natural_frequency_hz"]
    a.plot(t, d["force_cmd"] / 1e3, "k-", lw=1.2, label="target: command $-m\\ddot{x}_g$ / expected $x$")
    b.plot(t, d["x_expected"] * 1e3, "k-", lw=1.2)
    c.semilogy(d["freq_hz"], d["force_cmd_amplitude"] / 1e3, "k-", lw=1.2)
    for i, (name, run) in enumerate(d["runs"].items()):
        style: dict[str, Any] = dict(color=f"C{3 + i}", ls="--" if i == 0 else ":", lw=1.4)
        label = (f"{name}: normalised force error {run['force_error_pct']:.3g} %, displacement "
                 f"error {run['displacement_error_pct']:.3g} %, $|F/f_{{cmd}}|$ at fn {run['ratio_at_fn']:.2f}")
        a.plot(t, run["force"] / 1e3, label=label, **style)
        ae.plot(t, run["force_error"] / 1e3, **style)
        b.plot(t, run["x"] * 1e3, **style)
        be.plot(t, run["x_error"] * 1e3, **style)
        c.semilogy(d["freq_hz"], run["force_amplitude"] / 1e3, **style)
        r.semilogy(run["ratio_freq_hz"], run["ratio"], **style)
    cfg = next(iter(d["runs"].values()))["config"]
    f_model = np.linspace(0.05, 15, 600)
    model_label = {"none": "linear analog model, no correction: $aZ/((s+a)Z+k_h s)$",
                   "precorrected": "linear analog model, precorrected: $(aZ+k_h s)/((s+a)Z+k_h s)$"}
    r.semilogy(f_model, model_ratio(cfg, f_model, d["model"]), color="0.45", lw=1, ls="-.",
               label=model_label[d["model"]])
    for ax in (c, r):
        ax.axvline(fn, color="0.5", lw=0.8)
        ax.set(xlim=(0, 15), xlabel="frequency (Hz)")
    a.set(ylabel="force (kN)", title="(a) effective force")
    ae.set(ylabel="kN", title="(a) force error $F - f_{cmd}$ (normalised errors in the legend)")
    b.set(ylabel="displacement (mm)", title="(b) displacement relative to the floor")
    be.set(ylabel="mm", xlabel="record time (s)", title="(b) displacement error $x - x_{expected}$")
    a.set_xlim(t[0], t[-1])
    c.set(ylabel="Fourier amplitude (kN s)", title=f"(c) Fourier amplitude of the force\n(grey line: fn = {fn:.2f} Hz)")
    r.set(ylabel="$|F/f_{cmd}|$",
          title=f"(c) ratio $|F/f_{{cmd}}|$, ±{RATIO_HALF_BAND_HZ:g} Hz bands\n(grey line: fn = {fn:.2f} Hz)")
    lo = np.nanmin([np.nanmin(run["ratio"][(run["ratio_freq_hz"] > 0.2) & (run["ratio_freq_hz"] < 15)])
                    for run in d["runs"].values()])
    r.set_ylim(min(0.5, lo / 2), 2.0)
    for ax in (c, r):
        ax.yaxis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(ticker.NullFormatter())
    c.set_ylim(1e-3 * np.max(d["force_cmd_amplitude"]) / 1e3, None)
    for ax in (a, ae, b, be, c, r):
        ax.grid(alpha=0.3, which="both" if ax in (c, r) else "major")
    handles, labels = a.get_legend_handles_labels()
    h2, l2 = r.get_legend_handles_labels()
    fig.legend(handles + h2, labels + l2, loc="outside lower center", ncol=1, fontsize=8.5)
    fig.suptitle(title)
    return fig


def fig6(record: eft.Record, label: str, out: pathlib.Path, t0: float = 0.0,
         rate: Optional[float] = None, dpi: int = DPI) -> pathlib.Path:
    """90 gpm, no correction: the force is not delivered near the natural frequency."""
    d = fig6_data(record, t0, rate)
    print_errors("fig6", d)
    return save(plot_response(d, f"Fig. 6: expected and simulated response, 90 gpm, no correction, {label}"),
                out / "fig6_no_correction.png", dpi)


def fig10(record: eft.Record, label: str, out: pathlib.Path, t0: float = 0.0,
          rate: Optional[float] = None, dpi: int = DPI) -> pathlib.Path:
    """90 gpm with the velocity feedback correction: precorrected (the paper) and best."""
    d = fig10_data(record, t0, rate)
    print_errors("fig10", d)
    return save(plot_response(d, f"Fig. 10: with velocity feedback correction, 90 gpm, {label}"),
                out / "fig10_correction.png", dpi)


def print_errors(fig: str, d: dict[str, Any]) -> None:
    """The normalised errors and the ratio at fn of each run of ``d``, one line each."""
    for name, run in d["runs"].items():
        print(f"{fig} {name}: force normalised error {run['force_error_pct']:.3g} %, displacement "
              f"normalised error {run['displacement_error_pct']:.3g} %, |F/f_cmd| at fn "
              f"{run['ratio_at_fn']:.3f} (0.9-1.1 fn: {run['fourier_ratio_near_fn']:.3f})")


def save(fig: Any, path: pathlib.Path, dpi: int = DPI) -> pathlib.Path:
    """Write ``fig`` as PNG to ``path`` and close it."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--record", default=str(ROOT / "records" / "elcentro.csv"))
    ap.add_argument("--segment", nargs=2, type=float, default=(0.5, 2.5), metavar=("FROM_S", "TO_S"),
                    help="the record segment of Figs. 4 and 5 (s)")
    ap.add_argument("--rate", type=float, default=None, help="controller rate (Hz; default eft's, 4096)")
    ap.add_argument("--dpi", type=int, default=DPI, help=f"PNG resolution (default {DPI})")
    ap.add_argument("--out", required=True, help="directory for the PNG files (created)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # The 2 s segment of Figs. 4 and 5: the one whose demand first leaves the 15 gpm
    # envelope late in the segment while staying inside the 30 gpm one, as in the paper.
    short, t0 = load_segment(args.record, args.segment[0], args.segment[1])
    long, l0 = load_segment(args.record, None, 5.0)
    name = pathlib.Path(args.record).stem
    short_label = f"{name} {args.segment[0]:g}–{args.segment[1]:g} s"
    long_label = f"{name} 0–5 s"
    kw = dict(rate=args.rate, dpi=args.dpi)
    figures = (fig4(short, short_label, out, t0, **kw), fig5(short, short_label, out, t0, **kw),
               fig6(long, long_label, out, l0, **kw), fig10(long, long_label, out, l0, **kw))
    for path in figures:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
