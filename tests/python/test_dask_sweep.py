"""crates/eft-py/examples/dask_sweep.py on a 2-worker dask LocalCluster: every row of its
table and of its CSV equals a direct ``eft.run`` of the same point."""

import csv
import importlib.util
import math
import pathlib

import pytest

import eft
import dask.distributed as distributed

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "crates" / "eft-py" / "examples" / "dask_sweep.py"
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
AT2 = str(ROOT / "records" / "RSN6_IMPVALL_I-ELC180.AT2")


def load_example():
    spec = importlib.util.spec_from_file_location("dask_sweep", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_dask_sweep_rows_equal_direct_runs(tmp_path):
    sweep = load_example()
    records = {ELCENTRO: eft.Record.read(ELCENTRO, to_s=2.0), AT2: eft.Record.read(AT2, to_s=1.5)}
    points = sweep.sweep_points(list(records), ["30gpm", "90gpm"], [1024.0, 2048.0], ["none", "linear-pf"])
    assert len(points) == 16
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        table = sweep.run_sweep(client, records, points)
    out = tmp_path / "sweep.csv"
    sweep.write_csv(out, table)
    with pytest.raises(FileExistsError):
        sweep.write_csv(out, table)
    assert [p.name for p in tmp_path.iterdir()] == ["sweep.csv"]  # no temporary left over
    with open(out, newline="") as f:
        csv_rows = list(csv.DictReader(f))
    assert len(csv_rows) == len(points) == len(table["record"])
    metric_names = None
    for i, p in enumerate(points):
        cfg = eft.Config()
        cfg["valve.preset"] = p["valve"]
        cfg["controller.rate_hz"] = p["rate_hz"]
        pf = p["correction"] == "linear-pf"
        cfg["controller.correction"] = "none" if p["correction"] == "none" else "linear"
        cfg["controller.prediction"] = cfg["controller.feedforward"] = pf
        direct = eft.run(eft.Record.read(p["record"], to_s=2.0 if p["record"] == ELCENTRO else 1.5), cfg).metrics
        metric_names = list(direct)
        for k in sweep.POINT_COLUMNS:
            assert table[k][i] == p[k]
        for k, v in direct.items():
            assert same(table[k][i], v), (i, k, table[k][i], v)
            text = csv_rows[i][k]
            back = None if text == "" else (float(text) if isinstance(v, float) else text)
            assert same(back, v), (i, k, text, v)
    assert list(table) == [*sweep.POINT_COLUMNS, *metric_names]
    # The sweep means something: correction with prediction and feedforward tracks the
    # command better than none at every valve and rate.
    for i in range(0, len(points), 2):
        assert table["force_normalised_error_pct"][i + 1] < table["force_normalised_error_pct"][i] / 5


def test_dask_sweep_command_line(tmp_path):
    sweep = load_example()
    out = tmp_path / "cli.csv"
    argv = ["--records", ELCENTRO, "--to-s", "1.0", "--valves", "90gpm", "--rates", "1024",
            "--corrections", "none", "linear", "--out", str(out)]
    assert sweep.main(argv) == 0
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["correction"] for r in rows] == ["none", "linear"]
    assert sweep.main(argv) == 2  # exists, not overwritten without --force
