"""Segmentation and the dense CRF from numpy, against `sonomap segment` on the same real image."""

import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

import sonomap
from conftest import run_cli



def _shared() -> Path:
    shared = Path(os.environ.get("SONOMAP_SHARED") or Path(__file__).resolve().parents[3] / "shared")
    if not (shared / "models" / "mosaic_r3_scores.onnx").exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{shared}/models is missing (CI=true)")
        pytest.skip(f"{shared}/models not found: the segmentation tests need ../shared")
    return shared


def write_rgb_png(path: Path, image: np.ndarray) -> None:
    """An 8-bit RGB PNG of `image` (H,W,3) uint8, so the CLI segments exactly these pixels (the
    dataset reader's color is registered to the depth camera, not the JPEG as stored)."""
    h, w, _ = image.shape
    raw = b"".join(b"\0" + image[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def read_gray_png(path: Path) -> np.ndarray:
    """An 8-bit grayscale PNG (what `sonomap segment` writes), decoded with zlib alone."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, color = struct.unpack(">IIBB", body[:10])
            assert (depth, color) == (8, 0), "8-bit grayscale expected"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    out = np.zeros((height, width), np.uint8)
    prev = np.zeros(width, np.int32)
    for y in range(height):
        f = raw[y * (width + 1)]
        row = np.frombuffer(raw, np.uint8, width, y * (width + 1) + 1).astype(np.int32)
        cur = np.zeros(width, np.int32)
        for x in range(width):
            a = cur[x - 1] if x else 0
            b = prev[x]
            c = prev[x - 1] if x else 0
            if f == 0:
                p = 0
            elif f == 1:
                p = a
            elif f == 2:
                p = b
            elif f == 3:
                p = (a + b) // 2
            else:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (row[x] + p) & 255
        out[y] = cur
        prev = cur
    return out


@pytest.fixture(scope="module")
def kitchen():
    shared = _shared()
    ds = sonomap.open_dataset(str(shared / "data" / "7scenes-redkitchen"))
    return shared, ds[0]["color"]


@pytest.fixture(scope="module")
def kitchen_png(kitchen, tmp_path_factory):
    path = tmp_path_factory.mktemp("kitchen") / "color.png"
    write_rgb_png(path, kitchen[1])
    return path


def test_segment_equals_the_cli(kitchen, kitchen_png, cli, tmp_path):
    _, color = kitchen
    seg = sonomap.Segmenter(threads=1)
    assert seg.model == "mosaic_r3_s4_scores"
    out = seg.segment(color)
    h, w = color.shape[:2]
    assert out["labels"].shape == (h, w) and out["labels"].dtype == np.uint8
    assert out["confidence"].shape == (h, w) and out["confidence"].dtype == np.float32
    assert out["probabilities"].shape == (9, h, w) and out["probabilities"].dtype == np.float32
    assert np.allclose(out["probabilities"].sum(axis=0), 1.0, atol=1e-4)
    argmax = out["probabilities"].argmax(axis=0)
    labels = np.where(argmax == 8, 255, argmax).astype(np.uint8)
    assert np.array_equal(labels, out["labels"])
    cli_png = tmp_path / "labels.png"
    run_cli(cli, "segment", str(kitchen_png), "-o", str(cli_png))
    assert np.array_equal(read_gray_png(cli_png), out["labels"])
    # The kitchen frame: mostly wall, floor and furniture (as the C++ test finds).
    counts = np.bincount(out["labels"].ravel(), minlength=256)
    assert (counts[0] + counts[1] + counts[5]) / out["labels"].size > 0.7


def test_dense_crf_equals_the_cli(kitchen, kitchen_png, cli, tmp_path):
    _, color = kitchen
    out = sonomap.segment(color)
    refined = sonomap.dense_crf(color, out["probabilities"], iterations=5)
    assert refined["labels"].shape == out["labels"].shape
    assert np.all(refined["labels"] < 8)  # unknown filled (8-label CRF)
    cli_png = tmp_path / "crf.png"
    run_cli(cli, "segment", str(kitchen_png), "-o", str(cli_png), "--crf")
    assert np.array_equal(read_gray_png(cli_png), refined["labels"])


def test_segmentation_errors(kitchen):
    _, color = kitchen
    with pytest.raises(sonomap.Error, match='unknown model "nope"'):
        sonomap.Segmenter("nope")
    seg = sonomap.Segmenter()
    with pytest.raises(TypeError, match="image: expected dtype uint8"):
        seg.segment(color.astype(np.float32))
    with pytest.raises(ValueError, match=r"image: expected shape \(N, N, 3\)"):
        seg.segment(color[:, :, 0].copy())
    with pytest.raises(ValueError, match="not C-contiguous"):
        seg.segment(color[:, ::2])
    p = np.full((9, 4, 4), 1 / 9, np.float32)
    img = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(ValueError, match=r"probabilities: expected shape \(9, 4, 4\)"):
        sonomap.dense_crf(img, p[:, :3].copy())
    bad = p.copy()
    bad[0, 1, 1] = 0.9
    with pytest.raises(ValueError, match="pixel 5 sums to"):
        sonomap.dense_crf(img, bad)
    with pytest.raises(ValueError, match="mode: 'hsv'"):
        sonomap.dense_crf(img, p, mode="hsv")
    assert sonomap.dense_crf(img, p, iterations=0)["labels"].shape == (4, 4)
