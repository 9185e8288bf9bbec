"""Benchmarks of the eft Python package against the Rust command (see README.md here).

    EFT_BIN=target/release/eft .venv-test/bin/python benches/python/bench_py.py

1. ``eft.run`` on El Centro at 4096 Hz (the default configuration, one run) against
   ``eft run --record records/elcentro.csv --single --no-mcap`` (same run, whole process:
   start, record read, run, summary and table). Also ``eft.compare`` against the default
   ``eft run --no-mcap`` (the three-variant comparison set, in parallel on both sides).
2. ``Stepper.step`` per call and ``Stepper.step_many`` per period (20 000 periods of El
   Centro at 4096 Hz, the same linear-in-period command), for 1 and 5 masses; the
   difference is the per-call cost of crossing into Python.
3. Construction: ``Stepper(config)`` and ``Controller(config)`` the first time in a fresh
   interpreter and warm, and ``Stepper(config, record=El Centro)``.
4. Reading back the MCAP file of a 10 s run: ``eft.read_mcap`` against the ``mcap``
   package's reader decoding one topic with ``struct``.

Prints median, quartiles and min/max over ``--repeat`` samples; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")


def sample(fn: Callable[[], object], repeat: int, per: int = 1, warm: bool = True) -> list[float]:
    """``repeat`` wall times of ``fn()`` (s), each divided by ``per``; one warm-up first."""
    if warm:
        fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) / per)
    return out


def describe(name: str, xs: list[float], unit: str, scale: float) -> float:
    """Print one line of statistics; return the median (s)."""
    q = statistics.quantiles(xs, n=4) if len(xs) >= 2 else [xs[0]] * 3
    med = statistics.median(xs)
    print(
        f"{name:<44} median {med * scale:9.3f} {unit}   IQR {q[0] * scale:9.3f} - {q[2] * scale:9.3f}"
        f"   min {min(xs) * scale:9.3f}   max {max(xs) * scale:9.3f}   (n={len(xs)})"
    )
    return med


def building(n: int) -> eft.Config:
    """A uniform n-story shear building, 2000 kg and 2e7 N/m per story."""
    return eft.Config.from_toml(
        f"[specimen]\nmasses_kg = {[2000.0] * n}\nstory_stiffness_n_per_m = {[2e7] * n}\n"
        f"story_damping_n_s_per_m = {[2e4] * n}\n"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--eft-bin", default=os.environ.get("EFT_BIN", str(ROOT / "target" / "release" / "eft")))
    args = ap.parse_args()
    print(f"eft {eft.__version__}, Python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"load average {os.getloadavg()[0]:.2f} at start")

    # 1. Whole runs.
    rec = eft.Record.read(ELCENTRO)
    cfg = eft.Config()
    single = [args.eft_bin, "run", "--record", ELCENTRO, "--single", "--no-mcap"]
    compare = [args.eft_bin, "run", "--record", ELCENTRO, "--no-mcap"]

    def cli(argv: list[str]) -> Callable[[], object]:
        return lambda: subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)

    # Python and the CLI alternate, so both see the same load on a shared machine; the
    # ratio is taken pair by pair.
    pairs = {
        "eft.run vs eft run --single": (lambda: eft.run(rec, cfg), cli(single)),
        "Record.read + eft.run vs eft run --single": (lambda: eft.run(eft.Record.read(ELCENTRO), cfg), cli(single)),
        "eft.compare vs eft run (3 variants)": (lambda: eft.compare(rec, cfg), cli(compare)),
    }
    for name, (py, rust) in pairs.items():
        py(), rust()
        tp, tr = [], []
        for _ in range(args.repeat):
            tp += sample(py, 1, warm=False)
            tr += sample(rust, 1, warm=False)
        print(name)
        describe("  Python", tp, "ms", 1e3)
        describe("  CLI process", tr, "ms", 1e3)
        describe("  ratio Python / CLI (pairwise)", [p / r for p, r in zip(tp, tr)], "", 1.0)

    # 2. Stepping, on El Centro at the controller rate (a real command, not zeros).
    ag_all = rec.resample(1.0 / 4096.0).accel
    for n in (1, 5):
        c = building(n) if n > 1 else eft.Config()
        periods = 20_000
        ag = np.ascontiguousarray(ag_all[:periods])
        shape = (periods,) if n == 1 else (periods, n)
        out = {k: np.empty(shape) for k in ("force", "x")}

        def many() -> None:
            eft.Stepper(c).step_many(ag, out=out)

        build = describe(f"Stepper(config), {n} mass(es)", sample(lambda: eft.Stepper(c), args.repeat), "us", 1e6)
        per_many = describe(
            f"Stepper.step_many, {n} mass(es), per period",
            sample(many, args.repeat, per=periods), "us", 1e6,
        )
        calls = periods
        # The same command as step_many: linear from ag[k] to ag[k + 1] over period k.
        starts = [float(a) for a in ag]
        ramps = list(zip(starts, [*starts[1:], starts[-1]]))

        def loop() -> None:
            step = eft.Stepper(c).step
            for a, b in ramps:
                step(a, b)

        per_call = describe(f"Stepper.step, {n} mass(es), per call", sample(loop, args.repeat, per=calls), "us", 1e6)
        # Both timings include one Stepper construction; take it out of the per-step cost.
        many_net = per_many - build / periods
        call_net = per_call - build / calls
        print(f"  -> Python-call overhead of step(), {n} mass(es): {(call_net - many_net) * 1e6:.3f} us per period")

    # 3. Construction: the first in a fresh interpreter (what a script pays once) and warm.
    cfg = eft.Config()
    first = (
        "import time, eft; c = eft.Config(); t = time.perf_counter(); {what}; "
        "print(time.perf_counter() - t)"
    )
    for label, what in (
        ("Stepper(config), first in a process", "eft.Stepper(c)"),
        ("Controller(config), first in a process", "eft.Controller(c)"),
    ):
        code = first.format(what=what)
        times = [
            float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
            for _ in range(args.repeat)
        ]
        describe(label, times, "us", 1e6)
    describe("Controller(config), warm", sample(lambda: eft.Controller(cfg), args.repeat), "us", 1e6)
    describe(
        "Stepper(config, record=El Centro), warm (computes the expected response)",
        sample(lambda: eft.Stepper(cfg, record=rec), args.repeat), "ms", 1e3,
    )

    # 4. MCAP read-back of one 10 s run: eft.read_mcap (every topic, Rust) against the
    # mcap package decoding one topic in Python.
    import struct
    import tempfile

    from mcap.reader import make_reader

    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "ten.mcap"
        eft.run(rec.segment(0.0, 10.0), cfg).to_mcap(path)

        def generic() -> None:
            with open(path, "rb") as f:
                for _, _, m in make_reader(f).iter_messages(topics=["/runs"]):
                    struct.unpack_from("<15f", m.data, 4)

        describe("eft.read_mcap, 10 s run", sample(lambda: eft.read_mcap(path), args.repeat), "ms", 1e3)
        describe("mcap reader + struct, 10 s run", sample(generic, max(3, args.repeat // 4)), "ms", 1e3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
