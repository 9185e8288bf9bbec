"""eft.sdof_response (eft-core's exact linear SDOF map) against scipy.signal.lsim, a second
method, and against the exact El Centro peak of records/README.md."""

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import eft

ROOT = Path(__file__).resolve().parents[2]
M, K, C = 7940.0, 11.8e6, 12.2e3
G = 9.80665


def elcentro_at(dt: float) -> np.ndarray:
    data = np.loadtxt(ROOT / "records" / "elcentro.csv", delimiter=",", skiprows=1)
    t, ag = data[:, 0], data[:, 1] * G
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    return np.interp(t[0] + dt * np.arange(n), t, ag)


def test_sdof_response_equals_lsim_at_the_samples() -> None:
    dt = 1.0 / 1024.0
    ag = elcentro_at(dt)
    x, v = eft.sdof_response(ag, dt, M, K, C)
    a = np.array([[0.0, 1.0], [-K / M, -C / M]])
    sys = signal.StateSpace(a, [[0.0], [-1.0]], np.eye(2), [[0.0], [0.0]])
    _, y, _ = signal.lsim(sys, ag, dt * np.arange(len(ag)))
    assert len(x) == len(ag)
    scale = np.max(np.abs(y[:, 0]))
    assert np.max(np.abs(x - y[:, 0])) < 1e-9 * scale
    assert np.max(np.abs(v - y[:, 1])) < 1e-9 * np.max(np.abs(y[:, 1]))


def test_sdof_response_peak_is_the_exact_elcentro_peak() -> None:
    dt = 1.0 / 4096.0
    x, _ = eft.sdof_response(elcentro_at(dt), dt, M, K, C)
    # 6.86076 mm (records/README.md); sampling at dt misses at most ~2.3e-5 of it.
    assert abs(np.max(np.abs(x)) * 1e3 - 6.86076) / 6.86076 < 3e-5


def test_sdof_response_bad_input_raises_an_eft_error() -> None:
    with pytest.raises(eft.EftError):
        eft.sdof_response(np.array([0.0, np.nan]), 0.01, M, K, C)
    with pytest.raises(eft.EftError):
        eft.sdof_response(np.zeros(3), 0.01, -1.0, K, C)
