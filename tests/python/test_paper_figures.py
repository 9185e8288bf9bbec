"""crates/eft-py/examples/paper_figures.py: the paper's Figs. 4, 5, 6 and 10.

Each fix of issue #16 (paper figures) is checked against a number the example does not
compute itself: eft's envelope check, the configuration, eft's own metrics, numpy, the
presets' force-loop poles and a counterfactual run. The runs use a 1024 Hz controller to
keep the file fast; the figures' claims hold at every rate (docs/figures.md)."""

import importlib.util
import pathlib
import re
import struct
import zlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import eft  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "crates" / "eft-py" / "examples" / "paper_figures.py"
RECORD = ROOT / "records" / "elcentro.csv"
NAMES = ["fig4_force_tracking.png", "fig5_force_velocity.png", "fig6_no_correction.png", "fig10_correction.png"]
RATE = 1024.0
SEGMENT = (0.5, 2.5)


def load_example():
    spec = importlib.util.spec_from_file_location("paper_figures", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def pf():
    return load_example()


@pytest.fixture(scope="module")
def short(pf):
    return pf.load_segment(RECORD, *SEGMENT)


@pytest.fixture(scope="module")
def long(pf):
    return pf.load_segment(RECORD, None, 5.0)


@pytest.fixture(scope="module")
def d4(pf, short):
    return pf.fig4_data(*short, rate=RATE)


@pytest.fixture(scope="module")
def d5(pf, short):
    return pf.fig5_data(*short, rate=RATE)


@pytest.fixture(scope="module")
def d6(pf, long):
    return pf.fig6_data(*long, rate=RATE)


@pytest.fixture(scope="module")
def d10(pf, long):
    return pf.fig10_data(*long, rate=RATE)


def png_chunks(data):
    """The (type, payload) chunks of a PNG, checking the signature and every CRC."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, []
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert zlib.crc32(kind + body) == crc, kind
        chunks.append((kind, body))
        pos += 12 + length
    return chunks


def legend_texts(fig):
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_paper_figures_are_valid_pngs(tmp_path, capsys):
    mod = load_example()
    assert mod.main(["--out", str(tmp_path / "figs"), "--rate", str(RATE)]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(NAMES)
    for name in NAMES:
        chunks = png_chunks((tmp_path / "figs" / name).read_bytes())
        assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
        width, height = struct.unpack(">II", chunks[0][1][:8])
        assert 800 <= width <= 2000 and 600 <= height <= 2000, (name, width, height)
        pixels = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
        assert len(pixels) >= width * height * 3  # the whole image is there
        assert (tmp_path / "figs" / name).stat().st_size > 20_000, name  # not blank
    out = capsys.readouterr().out
    assert "fig10 precorrected: force normalised error" in out
    assert "fig5 15gpm: first exceeded at 2.43" in out


# ------------------------------------------------------------- Figs. 4 and 5: time axes


def test_fig4_and_fig5_time_axes_are_record_time(pf, short, d4, d5):
    record, t0 = short
    full = eft.Record.read(RECORD)
    # The segment's first sample is the full record's sample at 0.5 s.
    i0 = int(round(SEGMENT[0] / full.dt))
    assert t0 == pytest.approx(SEGMENT[0]) and full.time[i0] == pytest.approx(t0)
    assert record.accel[:5] == pytest.approx(full.accel[i0 : i0 + 5])
    for d in (d4, d5):
        assert d["time"][0] == pytest.approx(SEGMENT[0])
        assert d["time"][-1] == pytest.approx(SEGMENT[1], abs=2e-3)
    fig = pf.plot_fig4(d4, "elcentro")
    for ax in fig.axes:
        assert ax.get_xlim()[0] == pytest.approx(SEGMENT[0])
        for line in ax.get_lines():
            assert line.get_xdata()[0] == pytest.approx(SEGMENT[0])
    assert fig.axes[-1].get_xlabel() == "record time (s)"
    plt.close(fig)


def test_fig5_exceedance_is_the_envelope_checks_time_in_record_time(pf, short, d5):
    record, t0 = short
    cfg = pf.config(rate=RATE)
    on_segment = {v["name"]: v["first_exceedance_s"]
                  for v in eft.envelope(record, cfg, valves=list(pf.VALVES))["valves"]}
    on_record = {v["name"]: v["first_exceedance_s"]
                 for v in eft.envelope(eft.Record.read(RECORD), cfg, valves=list(pf.VALVES))["valves"]}
    # The 15 gpm valve leaves its envelope at 2.44 s of the record, 1.94 s into the segment.
    assert on_segment["15gpm"] == pytest.approx(1.94, abs=0.01)
    assert d5["exceedance_s"]["15gpm"] == pytest.approx(on_segment["15gpm"] + SEGMENT[0], abs=1e-12)
    # The whole record's check (its demand not restarted from rest at 0.5 s) agrees within
    # a few demand samples.
    assert d5["exceedance_s"]["15gpm"] == pytest.approx(on_record["15gpm"], abs=1e-3)
    assert on_record["15gpm"] == pytest.approx(2.44, abs=0.005)
    # The 30 gpm valve fails only at 2.53 s, after the segment: adequate here, as the 90 gpm.
    assert on_record["30gpm"] > SEGMENT[1]
    assert d5["exceedance_s"]["30gpm"] is None and d5["exceedance_s"]["90gpm"] is None
    # The marked point is the demand at that time.
    v, f = d5["exceedance_point"]["15gpm"]
    t = d5["exceedance_s"]["15gpm"]
    assert f == pytest.approx(np.interp(t, d5["time"], d5["force_cmd"]))
    fig = pf.plot_fig5(d5, "elcentro")
    assert any("15gpm" in s and "2.44 s" in s for s in legend_texts(fig))
    plt.close(fig)


def test_fig5_limit_lines_are_area_times_supply_pressure_and_340_kN_is_the_rating(pf, d5):
    cfg = eft.Config()
    a_ps = cfg["actuator.area_m2"] * cfg["actuator.supply_pressure_pa"]
    assert a_ps == pytest.approx(0.0174 * 17.2e6) and round(a_ps / 1e3) == 299
    assert d5["limit_n"] == pytest.approx(a_ps)
    fig = pf.plot_fig5(d5, "elcentro")
    limits = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid() == "force-limit"]
    assert len(limits) == 4  # +-A ps in both panels
    for ln in limits:
        assert abs(ln.get_ydata()[0]) * 1e3 == pytest.approx(a_ps)
    title = fig._suptitle.get_text()
    assert "340 kN (nominal)" in title and "299 kN" in title and "17.2 MPa" in title
    assert "340 kN actuator" not in title
    assert any("A p_s" in s and "299 kN" in s for s in legend_texts(fig))
    plt.close(fig)


# ------------------------------------------------------------- Fig. 4: why 30 gpm is best


def test_thirty_gpm_tracks_best_because_its_force_loop_is_fastest(pf, short, d4):
    record, _ = short
    # The poles the example computes from the configuration are the presets' (Rust's).
    presets = {name: float(re.search(r"a = (\d+) /s", desc).group(1))
               for section, name, desc in eft.presets() if section == "valve"}
    for valve in pf.VALVES:
        assert d4["valves"][valve]["pole_per_s"] == pytest.approx(presets[valve], abs=0.5)
    errors = {v: d4["valves"][v]["error_pct"] for v in pf.VALVES}
    assert min(errors, key=errors.get) == "30gpm" == d4["best"] == d4["fastest"]
    # The error falls as the pole rises: 90 gpm (158 /s) > 15 gpm (189 /s) > 30 gpm (377 /s).
    by_pole = sorted(pf.VALVES, key=lambda v: d4["valves"][v]["pole_per_s"])
    assert [errors[v] for v in by_pole] == sorted(errors.values(), reverse=True)
    # No valve is flow-limited: the uncorrected runs open the spool a third at most.
    assert max(d4["valves"][v]["peak_spool"] for v in pf.VALVES) < 0.4
    # Counterfactual: give the 15 and 90 gpm valves the 30 gpm pole (valve gain1 scaled)
    # and they track exactly as well.
    a30 = d4["valves"]["30gpm"]["pole_per_s"]
    for valve in ("15gpm", "90gpm"):
        cfg = pf.config(valve, rate=RATE)
        cfg["valve.gain1"] = cfg["valve.gain1"] * a30 / pf.force_loop_pole(cfg)
        assert pf.force_loop_pole(cfg) == pytest.approx(a30)
        err = eft.run(record, cfg).metrics["force_normalised_error_pct"]
        assert err == pytest.approx(errors["30gpm"], abs=0.5), valve
    fig = pf.plot_fig4(d4, "elcentro")
    title = fig._suptitle.get_text()
    assert "30gpm tracks best" in title and "377 /s" in title and "189 /s" in title and "158 /s" in title
    plt.close(fig)


# ---------------------------------------------------------------- Fig. 6(c): the notch


def test_fig6c_ratio_has_the_notch_at_fn_and_fig10c_is_near_one(pf, d6, d10):
    fn = d6["natural_frequency_hz"]
    (run,) = d6["runs"].values()
    f, ratio = run["ratio_freq_hz"], run["ratio"]
    # The band ratio is eft's own fourier_ratio_near_fn (0.9-1.1 fn) computed in numpy.
    assert pf.band_ratio(run["force"], d6["force_cmd"], d6["dt"], 0.9 * fn, 1.1 * fn) == pytest.approx(
        run["fourier_ratio_near_fn"], rel=1e-6)
    # The notch: at fn the force is under a tenth of the command, and under a quarter of
    # what it is below and above fn.
    assert run["ratio_at_fn"] < 0.1
    assert run["ratio_at_fn"] < 0.25 * np.nanmedian(ratio[(f > 1) & (f < 3)])
    assert run["ratio_at_fn"] < 0.25 * np.nanmedian(ratio[(f > 10) & (f < 14)])
    assert np.nanargmin(np.where((f > 1) & (f < 14), ratio, np.nan)) == pytest.approx(
        np.argmin(np.abs(f - fn)), abs=1)
    # It follows the linear analog model a Z / ((s + a) Z + kh s) away from the notch.
    sel = (f > 1) & (f < 4.5)
    model = pf.model_ratio(run["config"], f[sel], "none")
    assert np.max(np.abs(np.log(ratio[sel] / model))) < 0.2
    # With the correction the force is delivered at fn.
    for name, corrected in d10["runs"].items():
        assert corrected["ratio_at_fn"] == pytest.approx(1.0, abs=0.05), name
        assert corrected["fourier_ratio_near_fn"] == pytest.approx(1.0, abs=0.05), name
    # Precorrected follows its own model (a Z + kh s) / ((s + a) Z + kh s) within 10 %.
    pre = d10["runs"]["precorrected"]
    sel = (pre["ratio_freq_hz"] > 0.5) & (pre["ratio_freq_hz"] < 12)
    model = pf.model_ratio(pre["config"], pre["ratio_freq_hz"][sel], "precorrected")
    assert np.max(np.abs(np.log(pre["ratio"][sel] / model))) < 0.1
    # The plot: a log axis of |F/f_cmd| with fn marked.
    fig = pf.plot_response(d6, "Fig. 6")
    (ratio_ax,) = [ax for ax in fig.axes if "ratio" in ax.get_title()]
    assert ratio_ax.get_yscale() == "log"
    assert any(np.allclose(ln.get_xdata(), fn) for ln in ratio_ax.get_lines())
    assert f"fn = {fn:.2f} Hz" in ratio_ax.get_title()
    plt.close(fig)


# ---------------------------------------------------------------- Fig. 10: error figures


def test_fig10_error_figures_are_numpys_normalised_rms_of_the_plotted_errors(pf, long, d10, capsys):
    assert len(d10["runs"]) == 2
    fig = pf.plot_response(d10, "Fig. 10")
    texts = legend_texts(fig)
    (force_err_ax,) = [ax for ax in fig.axes if "force error" in ax.get_title()]
    (disp_err_ax,) = [ax for ax in fig.axes if "displacement error" in ax.get_title()]
    for i, (name, run) in enumerate(d10["runs"].items()):
        # eft's normalisation: 100 std(y - target) / std(target), population std.
        e_f = 100 * np.std(run["force"] - d10["force_cmd"]) / np.std(d10["force_cmd"])
        e_x = 100 * np.std(run["x"] - d10["x_expected"]) / np.std(d10["x_expected"])
        assert run["force_error_pct"] == pytest.approx(e_f, rel=1e-9)
        assert run["displacement_error_pct"] == pytest.approx(e_x, rel=1e-9)
        assert pf.normalised_error(run["force"], d10["force_cmd"]) == pytest.approx(e_f, rel=1e-12)
        # Printed in the figure, and the error traces are the plotted F - f_cmd, x - x_expected.
        assert any(t.startswith(name) and f"{e_f:.3g} %" in t and f"{e_x:.3g} %" in t for t in texts), name
        assert force_err_ax.get_lines()[i].get_ydata() * 1e3 == pytest.approx(run["force"] - d10["force_cmd"])
        assert disp_err_ax.get_lines()[i].get_ydata() * 1e-3 == pytest.approx(run["x"] - d10["x_expected"])
    plt.close(fig)
    # The correction's whole point: both runs far below the uncorrected 81 %, the best
    # mode below the precorrected one.
    pre, best = d10["runs"].values()
    assert best["force_error_pct"] < pre["force_error_pct"] < 10
    # And printed on stdout.
    pf.print_errors("fig10", d10)
    out = capsys.readouterr().out
    for name, run in d10["runs"].items():
        assert f"fig10 {name}: force normalised error {run['force_error_pct']:.3g} %" in out


# ------------------------------------------------------------------------------ legends


def overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_legends_cover_no_axes_and_no_title(pf, d4, d5, d6, d10):
    figures = [pf.plot_fig4(d4, "x"), pf.plot_fig5(d5, "x"),
               pf.plot_response(d6, "Fig. 6"), pf.plot_response(d10, "Fig. 10")]
    for fig in figures:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        assert all(ax.get_legend() is None for ax in fig.axes)
        assert fig.legends
        title = fig._suptitle.get_window_extent(renderer)
        for leg in fig.legends:
            box = leg.get_window_extent(renderer)
            assert not overlaps(box, title), fig._suptitle.get_text()
            for ax in fig.axes:
                assert not overlaps(box, ax.get_tightbbox(renderer)), (fig._suptitle.get_text(), ax.get_title())
        plt.close(fig)
