"""eft against its peers on one problem, in one process.

The problem: the linear SDOF of the paper's Table 1 (docs/model.md; m = 7940 kg, k = 11.8e6 N/m,
c = 12.2e3 N s/m) from rest under the El Centro record (records/elcentro.csv, in g),
resampled linearly at dt = 1/1024 s and 1/4096 s. Every solver gets the same resampled
ground acceleration and returns the relative displacement at the same instants. The
reference is the exact peak of the record taken as linear between its samples,
6.86076 mm (records/README.md).

Reported per solver and dt: wall time of one whole response, median over repeats (with
the spread, min to max), and the peak |x| error against the exact value.

Run through benches/peers/run, which installs the peers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Callable

import numpy as np

M, K, C = 7940.0, 11.8e6, 12.2e3
G = 9.80665
EXACT_PEAK_MM = 6.86076


def elcentro(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and ground acceleration (m/s^2) of the record."""
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1] * G


def resample(t: np.ndarray, ag: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The record linear between samples, read every dt over its duration."""
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    tt = t[0] + dt * np.arange(n)
    return tt, np.interp(tt, t, ag)


def state_space() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x'' = -(k x + c x')/m - ag, state (x, x'), input ag, output x."""
    a = np.array([[0.0, 1.0], [-K / M, -C / M]])
    b = np.array([[0.0], [-1.0]])
    return a, b, np.array([[1.0, 0.0]]), np.array([[0.0]])


def solve_eft(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    import eft

    x, _ = eft.sdof_response(ag, dt, M, K, C)
    return x


def solve_lsim(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    from scipy import signal

    _, y, _ = signal.lsim(signal.StateSpace(*state_space()), ag, t)
    return y


def solve_ivp_rk45(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    from scipy.integrate import solve_ivp

    slope = np.diff(ag) / dt
    n = len(ag)

    def rhs(tau: float, y: np.ndarray) -> list[float]:
        # The record linear between samples (np.interp per call would double the cost).
        i = min(int(tau / dt), n - 2)
        a = ag[i] + slope[i] * (tau - i * dt)
        return [y[1], -(K * y[0] + C * y[1]) / M - a]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), [0.0, 0.0], method="RK45", t_eval=t, rtol=1e-8, atol=1e-12
    )
    return sol.y[0]


def solve_control(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    import control

    sys = control.ss(*state_space())
    return np.asarray(control.forced_response(sys, T=t, U=ag).outputs)


def solve_opensees(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    import openseespy.opensees as ops

    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ops.node(1, 0.0)
    ops.node(2, 0.0)
    ops.fix(1, 1)
    ops.mass(2, M)
    ops.uniaxialMaterial("Elastic", 1, K)
    ops.uniaxialMaterial("Viscous", 2, C, 1.0)
    ops.element("zeroLength", 1, 1, 2, "-mat", 1, 2, "-dir", 1, 1)
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *ag.tolist())
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)  # average acceleration
    ops.analysis("Transient")
    x = np.zeros(len(ag))
    for i in range(1, len(ag)):
        ops.analyze(1, dt)
        x[i] = ops.nodeDisp(2, 1)
    ops.wipe()
    return x


def solve_sdof(t: np.ndarray, ag: np.ndarray, dt: float) -> np.ndarray:
    import sdof

    u, _, _ = sdof.integrate(-M * ag, dt, k=K, c=C, m=M)
    return np.asarray(u)


SOLVERS: list[tuple[str, str, Callable[..., np.ndarray], int]] = [
    # name, method, function, repeats
    ("eft", "exact map, linear input (Rust)", solve_eft, 51),
    ("sdof", "Newmark average accel. (C)", solve_sdof, 51),
    ("scipy lsim", "matrix exponential, linear input", solve_lsim, 21),
    ("python-control", "forced_response", solve_control, 21),
    ("openseespy", "Newmark average acceleration", solve_opensees, 3),
    ("solve_ivp", "RK45, rtol 1e-8, atol 1e-12", solve_ivp_rk45, 3),
]


def timed(f: Callable[[], np.ndarray], repeats: int) -> tuple[np.ndarray, list[float]]:
    out = f()  # warm-up: imports, first-call set-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return out, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    t, ag = elcentro(Path("records/elcentro.csv"))
    print(f"linear SDOF m={M} kg k={K} N/m c={C} N s/m on records/elcentro.csv")
    print(f"exact peak {EXACT_PEAK_MM} mm; wall time per response, median (min-max)\n")
    print("error %: sampled peak |x| against the exact peak (the exact solution sampled at dt")
    print("misses the peak between samples by up to ~0.02 % at 1/1024 s); dev um: largest")
    print("|x - x_lsim| over the samples (lsim is exact at the samples for a linear input)\n")
    header = (
        f"{'dt':>8}  {'solver':<15}{'method':<35}{'median ms':>11}{'min-max ms':>20}"
        f"{'peak mm':>10}{'error %':>10}{'dev um':>10}{'/ eft':>9}"
    )
    print(header)
    for rate in (1024, 4096):
        dt = 1.0 / rate
        tt, a = resample(t, ag, dt)
        rows = []
        for name, method, f, repeats in SOLVERS:
            reps = max(1, repeats // 5) if args.quick else repeats
            try:
                x, times = timed(lambda: f(tt, a, dt), reps)
            except Exception as e:  # a peer that fails to install or run is reported
                rows.append((name, method, None, [], 0.0, str(e)))
                continue
            peak = float(np.max(np.abs(x))) * 1e3
            rows.append((name, method, statistics.median(times), times, peak, x))
        eft_time = rows[0][2]
        x_lsim = next(r[5] for r in rows if r[0] == "scipy lsim" and r[2] is not None)
        for name, method, med, times, peak, x_or_error in rows:
            if med is None:
                print(f"1/{rate:<6}  {name:<15}{method:<35}  failed: {x_or_error}")
                continue
            spread = f"{min(times) * 1e3:.3f}-{max(times) * 1e3:.3f}"
            error = 100.0 * (peak - EXACT_PEAK_MM) / EXACT_PEAK_MM
            dev = float(np.max(np.abs(np.asarray(x_or_error) - x_lsim))) * 1e6
            print(
                f"1/{rate:<6}  {name:<15}{method:<35}{med * 1e3:>11.3f}{spread:>20}"
                f"{peak:>10.5f}{error:>+10.4f}{dev:>10.4f}{med / eft_time:>8.1f}x"
            )
        print()


if __name__ == "__main__":
    main()
