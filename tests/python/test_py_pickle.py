"""Records, configurations and run results pickle and copy, so they travel to Dask and
multiprocessing workers as they are: a run on a worker process equals the same run here."""

import concurrent.futures
import copy
import multiprocessing
import pathlib
import pickle

import numpy as np
import pytest

import eft
import dask.distributed as distributed

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")


def same_result(a, b):
    assert a.summary == b.summary
    assert a.config == b.config
    assert a.record == b.record
    assert a.dt == b.dt
    for name in ("time", "ground_accel", "tripped"):
        assert np.array_equal(a[name], b[name]), name
    for sa, sb in zip(a.actuators + a.masses, b.actuators + b.masses, strict=True):
        assert sa.keys() == sb.keys()
        for k in sa:
            assert np.array_equal(sa[k], sb[k]), k


def processed_record():
    return eft.Record.read(ELCENTRO, to_s=2.0).scale(1.5).resample(0.01)


def test_a_record_survives_pickle_and_copy_with_its_provenance():
    rec = processed_record()
    for clone in (
        pickle.loads(pickle.dumps(rec)),
        pickle.loads(pickle.dumps(rec, protocol=5)),
        copy.copy(rec),
        copy.deepcopy(rec),
    ):
        assert clone == rec
        assert clone.provenance == rec.provenance
        assert np.array_equal(clone.accel, rec.accel)


def test_a_tampered_record_pickle_is_refused_by_name():
    reduce, args = rec_state = processed_record().__reduce__()
    assert rec_state
    bad = list(args)
    bad[1] = np.array([0.0, np.nan])
    with pytest.raises(eft.RecordError, match=r"restored samples\):2: .*not finite"):
        reduce(*bad)


def test_a_config_survives_pickle_and_copy():
    cfg = eft.Config()
    cfg["valve.preset"] = "30gpm"
    cfg["controller.correction"] = "nonlinear"
    cfg["interlocks.ramp_down_s"] = 0.05
    for clone in (pickle.loads(pickle.dumps(cfg)), copy.copy(cfg), copy.deepcopy(cfg)):
        assert clone == cfg
        assert clone is not cfg
    clone = copy.deepcopy(cfg)
    clone["valve.preset"] = "90gpm"
    assert cfg["valve.preset"] == "30gpm"


def test_a_run_result_survives_pickle_and_copy():
    res = eft.run(processed_record(), eft.Config())
    for clone in (pickle.loads(pickle.dumps(res)), copy.copy(res), copy.deepcopy(res)):
        same_result(clone, res)
        assert not clone["force"].flags.writeable


def jobs():
    records = [eft.Record.read(ELCENTRO, to_s=t) for t in (1.0, 1.5)]
    configs = []
    for valve in ("30gpm", "90gpm"):
        cfg = eft.Config()
        cfg["valve.preset"] = valve
        configs.append(cfg)
    return [(r, c) for r in records for c in configs]


def test_runs_on_a_process_pool_equal_runs_here():
    pairs = jobs()
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        remote = list(pool.map(eft.run, *zip(*pairs)))
    for (rec, cfg), got in zip(pairs, remote, strict=True):
        same_result(got, eft.run(rec, cfg))


def test_client_map_of_eft_run_on_a_two_process_dask_cluster():
    pairs = jobs()
    records, configs = zip(*pairs)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        futures = client.map(eft.run, records, configs, pure=False)
        remote = client.gather(futures)
    for (rec, cfg), got in zip(pairs, remote, strict=True):
        same_result(got, eft.run(rec, cfg))
