"""The paper's Figs. 4, 5, 6 and 10 (Dimig et al. 1999) from eft runs, as PNG files.

    python crates/eft-py/examples/paper_figures.py --out figures/

- fig4_force_tracking.png: effective force command -m ag and the actuator force, no
  correction, for the 15, 30 and 90 gpm valves on a 2 s El Centro segment.
- fig5_force_velocity.png: the force-velocity envelopes of the three valves (spool opening
  80 %) and the demand of the 2 s segment (f_cmd against the expected velocity).
- fig6_no_correction.png: 90 gpm valve, 5 s segment, no correction: (a) force, (b)
  displacement expected vs simulated, (c) Fourier amplitude of command and force; the
  force cannot be delivered at the natural frequency.
- fig10_correction.png: the same with the velocity feedback correction: the paper's
  precorrected signal (expected velocity, linear law) and the best digital mode (measured
  velocity, linear law, prediction and feedforward).

The specimen, actuator and controller are eft's defaults (the paper's SDOF and 340 kN
actuator, a digital controller at 4096 Hz with one period of delay); the paper's own
controller was analog. Plots use kN, mm, s and Hz; everything inside is SI.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from typing import Any, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import eft  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]
VALVES = ("15gpm", "30gpm", "90gpm")
DPI = 120


def config(valve: str = "90gpm", correction: str = "none", **controller: Any) -> eft.Config:
    """eft's default configuration with ``valve`` and the controller's ``correction``."""
    cfg = eft.Config()
    cfg["valve.preset"] = valve
    cfg["controller.correction"] = correction
    for k, v in controller.items():
        cfg[f"controller.{k}"] = v
    return cfg


def fourier_amplitude(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and Fourier amplitude |Y(f)| (signal units times s) of ``y``."""
    return np.fft.rfftfreq(len(y), dt), np.abs(np.fft.rfft(y)) * dt


def fig4(record: eft.Record, label: str, out: pathlib.Path) -> pathlib.Path:
    """Force command vs actuator force, no correction, one panel per valve."""
    fig, axes = plt.subplots(len(VALVES), 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    for ax, valve in zip(axes, VALVES):
        res = eft.run(record, config(valve))
        ax.plot(res.time, res["force_cmd"] / 1e3, "k-", lw=1.2, label="command $-m\\ddot{x}_g$")
        ax.plot(res.time, res["force"] / 1e3, "C3--", lw=1.2, label="actuator force $F$")
        err = res.metrics["force_normalised_error_pct"]
        ax.set_title(f"{valve} servovalve, no correction (normalised error {err:.0f} %)", fontsize=10)
        ax.set_ylabel("force (kN)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fig. 4: effective force command and actuator force, {label}")
    return save(fig, out / "fig4_force_tracking.png")


def fig5(record: eft.Record, label: str, out: pathlib.Path) -> pathlib.Path:
    """Force-velocity envelopes of the valves and the demand of ``record``: (a) whole,
    (b) near the demand."""
    rep = eft.envelope(record, config(), valves=list(VALVES), alpha=0.8)
    # The demand: f_cmd against the expected velocity, as the envelope check uses them.
    res = eft.run(record, config())
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.2), layout="constrained")
    for ax in axes:
        for i, v in enumerate(rep["valves"]):
            # Eq. (5): sgn(v) F <= fmax (1 - v^2 / (alpha vmax)^2) and |F| <= fmax; the
            # boundary runs along each parabola from F = +-fmax to F = -+fmax.
            fmax, usable = v["f_max_n"], v["usable_velocity_m_per_s"]
            f = np.linspace(fmax, -fmax, 201)
            vel = usable * np.sqrt(1 - f / fmax)
            status = "adequate" if v["adequate"] else f"exceeded at {v['first_exceedance_s']:.2f} s"
            legend = f"{v['name']} envelope ($\\alpha$ = 0.8): {status}"
            ax.plot(vel * 1e3, f / 1e3, color=f"C{i}", lw=1.5, label=legend)
            ax.plot(-vel * 1e3, -f / 1e3, color=f"C{i}", lw=1.5)
        ax.axhline(rep["f_max_n"] / 1e3, color="0.4", lw=0.8, ls="--")
        ax.axhline(-rep["f_max_n"] / 1e3, color="0.4", lw=0.8, ls="--", label="$\\pm A p_s$")
        ax.plot(res["v_expected"] * 1e3, res["force_cmd"] / 1e3, "k-", lw=0.8,
                label="demand: $-m\\ddot{x}_g$ vs expected velocity")
        ax.set_xlabel("actuator velocity (mm/s)")
        ax.set_ylabel("actuator force (kN)")
        ax.grid(alpha=0.3)
    axes[0].set_title("(a) envelopes")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=9)
    peak_f = np.max(np.abs(res["force_cmd"]))
    peak_v = np.max(np.abs(res["v_expected"]))
    axes[1].set(xlim=(-2.2 * peak_v * 1e3, 2.2 * peak_v * 1e3), ylim=(-3 * peak_f / 1e3, 3 * peak_f / 1e3),
                title="(b) near the demand")
    fig.suptitle(f"Fig. 5: force-velocity requirement, {label}, 340 kN actuator")
    return save(fig, out / "fig5_force_velocity.png")


def response_figure(
    record: eft.Record, runs: Sequence[tuple[str, eft.RunResult]], title: str, path: pathlib.Path
) -> pathlib.Path:
    """Force, displacement and Fourier amplitude of the force, expected against ``runs``."""
    ref = runs[0][1]
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(8, 9.5), constrained_layout=True)
    a.plot(ref.time, ref["force_cmd"] / 1e3, "k-", lw=1.2, label="command $-m\\ddot{x}_g$")
    b.plot(ref.time, ref["x_expected"] * 1e3, "k-", lw=1.2, label="expected")
    f, amp = fourier_amplitude(ref["force_cmd"], ref.dt)
    c.plot(f, amp / 1e3, "k-", lw=1.2, label="command $-m\\ddot{x}_g$")
    for i, (name, res) in enumerate(runs):
        style = dict(color=f"C{3 + i}", ls="--" if i == 0 else ":", lw=1.3)
        a.plot(res.time, res["force"] / 1e3, label=f"actuator force, {name}", **style)
        b.plot(res.time, res["x"] * 1e3, label=f"simulated, {name}", **style)
        f, amp = fourier_amplitude(res["force"], res.dt)
        c.plot(f, amp / 1e3, label=f"actuator force, {name}", **style)
    fn = ref.summary["natural_frequency_hz"]
    c.axvline(fn, color="0.5", lw=0.8)
    c.annotate(f"fn = {fn:.2f} Hz", (fn, 0.95), xycoords=("data", "axes fraction"), xytext=(4, 0),
               textcoords="offset points", fontsize=8, va="top")
    a.set(xlabel="time (s)", ylabel="force (kN)", title="(a) effective force")
    b.set(xlabel="time (s)", ylabel="displacement (mm)", title="(b) displacement relative to the floor")
    c.set(xlabel="frequency (Hz)", ylabel="Fourier amplitude (kN s)", xlim=(0, 15),
          title="(c) Fourier amplitude of the force")
    for ax in (a, b, c):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(title)
    return save(fig, path)


def fig6(record: eft.Record, label: str, out: pathlib.Path) -> pathlib.Path:
    """90 gpm, no correction: the force is not delivered near the natural frequency."""
    res = eft.run(record, config("90gpm", "none"))
    return response_figure(
        record,
        [("no correction", res)],
        f"Fig. 6: expected and simulated response, 90 gpm, no correction, {label}",
        out / "fig6_no_correction.png",
    )


def fig10(record: eft.Record, label: str, out: pathlib.Path) -> pathlib.Path:
    """90 gpm with the velocity feedback correction: precorrected (the paper) and best."""
    pre = eft.run(record, config("90gpm", "linear", velocity_source="precorrected"))
    best = eft.run(record, config("90gpm", "linear", prediction=True, feedforward=True))
    return response_figure(
        record,
        [("precorrected", pre), ("measured v + prediction + feedforward", best)],
        f"Fig. 10: with velocity feedback correction, 90 gpm, {label}",
        out / "fig10_correction.png",
    )


def save(fig: Any, path: pathlib.Path) -> pathlib.Path:
    """Write ``fig`` as PNG to ``path`` and close it."""
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--record", default=str(ROOT / "records" / "elcentro.csv"))
    ap.add_argument("--segment", nargs=2, type=float, default=(0.5, 2.5), metavar=("FROM_S", "TO_S"),
                    help="the record segment of Figs. 4 and 5 (s)")
    ap.add_argument("--out", required=True, help="directory for the PNG files (created)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # The 2 s segment of Figs. 4 and 5: the one whose demand first leaves the 15 gpm
    # envelope late in the segment while staying inside the 30 gpm one, as in the paper.
    short = eft.Record.read(args.record, from_s=args.segment[0], to_s=args.segment[1])
    long = eft.Record.read(args.record, to_s=5.0)
    name = pathlib.Path(args.record).stem
    short_label = f"{name} {args.segment[0]:g}-{args.segment[1]:g} s"
    long_label = f"{name} 0-5 s"
    figures = (fig4(short, short_label, out), fig5(short, short_label, out),
               fig6(long, long_label, out), fig10(long, long_label, out))
    for path in figures:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
