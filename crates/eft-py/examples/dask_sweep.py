"""A sweep of eft runs on dask.distributed: records x valves x controller rates x
correction modes, one ``eft.run`` per task, gathered into one table and written to CSV.

    python crates/eft-py/examples/dask_sweep.py --out sweep.csv                 # LocalCluster
    python crates/eft-py/examples/dask_sweep.py --scheduler tcp://host:8786 \\
        --records records/elcentro.csv records/RSN6_IMPVALL_I-ELC180.AT2 --out sweep.csv

Records are read here, on the client, and travel to the workers as they are (eft's
records, configurations and results pickle), so the workers need eft installed but not
the record files. The sweep is ``client.map(eft.run, records, configs)``; only each
result's metrics come back to the client. Each run is deterministic, so the
table does not depend on the number of workers or the order tasks finish in (rows are
in sweep order). The CSV is written to a temporary file next to ``--out`` and renamed
over it, so a reader never sees half a table.

For ``eft.batch`` (the same sweep in Rust threads, one process) see the package README;
this script is for spreading a large sweep over many machines.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import operator
import os
import pathlib
import sys
import tempfile
from typing import Any, Optional, Sequence


import eft

ROOT = pathlib.Path(__file__).resolve().parents[3]

#: Correction modes: name -> (controller.correction, prediction and feedforward on).
CORRECTIONS: dict[str, tuple[str, bool]] = {
    "none": ("none", False),
    "linear": ("linear", False),
    "nonlinear": ("nonlinear", False),
    "linear-pf": ("linear", True),
    "nonlinear-pf": ("nonlinear", True),
}

#: The columns describing a sweep point, before the metric columns.
POINT_COLUMNS = ("record", "valve", "rate_hz", "correction")


def sweep_points(
    records: Sequence[str], valves: Sequence[str], rates: Sequence[float], corrections: Sequence[str]
) -> list[dict[str, Any]]:
    """Every combination, records outermost, as dicts of the POINT_COLUMNS."""
    for c in corrections:
        if c not in CORRECTIONS:
            raise ValueError(f"correction mode {c!r}: expected one of {sorted(CORRECTIONS)}")
    return [
        {"record": r, "valve": v, "rate_hz": float(hz), "correction": c}
        for r, v, hz, c in itertools.product(records, valves, rates, corrections)
    ]


def point_config(base: eft.Config, point: dict[str, Any]) -> eft.Config:
    """The configuration of one sweep point: ``base`` with its valve, rate and correction."""
    cfg = base.copy()
    cfg["valve.preset"] = point["valve"]
    cfg["controller.rate_hz"] = point["rate_hz"]
    correction, pf = CORRECTIONS[point["correction"]]
    cfg["controller.correction"] = correction
    cfg["controller.prediction"] = pf
    cfg["controller.feedforward"] = pf
    return cfg


def run_sweep(
    client: Any,
    records: dict[str, eft.Record],
    points: Sequence[dict[str, Any]],
    base: Optional[eft.Config] = None,
) -> dict[str, list[Any]]:
    """Run every point on the dask ``client``; the table as a dict of columns, in sweep
    order. ``records`` maps each point's record name to the record."""
    base = base or eft.Config()
    # One copy of each record on the cluster, shared by its tasks.
    shared = {name: client.scatter(rec, broadcast=True) for name, rec in records.items()}
    configs = [point_config(base, p) for p in points]
    runs = client.map(eft.run, [shared[p["record"]] for p in points], configs, pure=False)
    # The results stay on the workers; only their metrics travel back.
    metrics = client.gather(client.map(operator.attrgetter("metrics"), runs, pure=False))
    return to_table([{**p, **m} for p, m in zip(points, metrics, strict=True)])


def to_table(rows: Sequence[dict[str, Any]]) -> dict[str, list[Any]]:
    """Rows (dicts with the same keys) as a dict of columns."""
    if not rows:
        return {}
    return {k: [r[k] for r in rows] for k in rows[0]}


def as_dataframe(table: dict[str, list[Any]]) -> Any:
    """The table as a pandas DataFrame (pandas is optional, imported only here)."""
    import pandas as pd  # noqa: PLC0415 - optional dependency

    return pd.DataFrame(table)


def _cell(v: Any) -> str:
    # repr() of a float is the shortest text that parses back to the same float.
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(path: os.PathLike[str] | str, table: dict[str, list[Any]], overwrite: bool = False) -> None:
    """Write ``table`` as CSV atomically: a temporary file in the same directory, renamed
    over ``path`` once complete. Raises FileExistsError unless ``overwrite``."""
    path = pathlib.Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(17, "output exists (pass --force to overwrite)", str(path))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(table.keys())
            for row in zip(*table.values()):
                w.writerow([_cell(v) for v in row])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--records", nargs="+", default=[str(ROOT / "records" / "elcentro.csv")])
    ap.add_argument("--to-s", type=float, default=None, help="use each record up to this time (s)")
    ap.add_argument("--valves", nargs="+", default=["15gpm", "30gpm", "90gpm"])
    ap.add_argument("--rates", nargs="+", type=float, default=[1024.0, 2048.0, 4096.0])
    ap.add_argument("--corrections", nargs="+", default=["none", "linear", "linear-pf"],
                    choices=sorted(CORRECTIONS))
    ap.add_argument("--config", help="base configuration TOML (default: the built-in one)")
    ap.add_argument("--scheduler", help="address of a dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    ap.add_argument("--out", required=True, help="CSV file to write")
    ap.add_argument("--force", action="store_true", help="overwrite --out")
    args = ap.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    base = eft.Config.load(args.config) if args.config else eft.Config()
    records = {r: eft.Record.read(r, to_s=args.to_s) for r in args.records}
    points = sweep_points(args.records, args.valves, args.rates, args.corrections)
    if pathlib.Path(args.out).exists() and not args.force:
        print(f"{args.out}: exists (pass --force to overwrite)", file=sys.stderr)
        return 2
    if args.scheduler:
        with Client(args.scheduler) as client:
            table = run_sweep(client, records, points, base)
    else:
        # Threads suffice: eft.run releases the GIL while Rust runs.
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=False,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            table = run_sweep(client, records, points, base)
    write_csv(args.out, table, overwrite=args.force)
    print(f"{len(points)} runs -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
