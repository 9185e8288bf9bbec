"""crates/eft-py/examples/paper_figures.py writes the paper's Figs. 4, 5, 6 and 10 as
valid PNG files of a readable size."""

import importlib.util
import pathlib
import struct
import zlib

import pytest

import eft
import matplotlib  # noqa: F401  (the example needs it)

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "crates" / "eft-py" / "examples" / "paper_figures.py"
NAMES = ["fig4_force_tracking.png", "fig5_force_velocity.png", "fig6_no_correction.png", "fig10_correction.png"]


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


def test_paper_figures_are_valid_pngs(tmp_path):
    spec = importlib.util.spec_from_file_location("paper_figures", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(NAMES)
    for name in NAMES:
        chunks = png_chunks((tmp_path / "figs" / name).read_bytes())
        assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
        width, height = struct.unpack(">II", chunks[0][1][:8])
        assert 800 <= width <= 2000 and 600 <= height <= 2000, (name, width, height)
        pixels = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
        assert len(pixels) >= width * height * 3  # the whole image is there
        assert (tmp_path / "figs" / name).stat().st_size > 20_000, name  # not blank
