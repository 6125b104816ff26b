"""sonomap.Mapper and open_dataset: the same map as `sonomap map` on the same frames."""

import os
from pathlib import Path

import numpy as np
import pytest

import sonomap
from conftest import DATASET, FRAMES, RESOLUTION_M, run_cli


def test_open_dataset_frames():
    ds = sonomap.open_dataset(DATASET)
    assert len(ds) == FRAMES
    f = ds[0]
    h, w = f["depth"].shape
    assert f["depth"].dtype == np.float32
    assert f["color"].dtype == np.uint8 and f["color"].shape == (h, w, 3)
    assert f["labels"].dtype == np.uint8 and f["labels"].shape == (h, w)
    assert f["K"].shape == (3, 3) and f["K"][2, 2] == 1.0
    assert f["pose"].shape == (4, 4) and np.allclose(f["pose"][3], [0, 0, 0, 1])
    R = f["pose"][:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert [fr["index"] for fr in ds] == list(range(FRAMES))
    assert ds[-1]["index"] == FRAMES - 1


def test_mapper_equals_cli_map(cli_map_path, tmp_path):
    mapper = sonomap.Mapper(resolution_m=RESOLUTION_M)
    for f in sonomap.open_dataset(DATASET):
        stats = mapper.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])
        assert stats["points"] > 0
    assert mapper.frames == FRAMES
    built = mapper.finish()
    cli = sonomap.load_map(str(cli_map_path))
    assert built.stats() == {**cli.stats(), "memory_bytes": built.stats()["memory_bytes"]}
    a, b = built.voxels(), cli.voxels()
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    out = tmp_path / "python.smap"
    built.save(str(out))
    assert out.read_bytes() == cli_map_path.read_bytes()


def test_mapper_without_color_and_labels():
    f = sonomap.open_dataset("synthetic:office:1")[0]
    mapper = sonomap.Mapper(resolution_m=0.1, max_range_m=3.0, stride_px=4)
    mapper.add_frame(f["depth"], None, f["K"], f["pose"])
    v = mapper.map.voxels()
    assert len(v["material"]) > 0
    assert np.all(v["material"] == 255) and not v["colors"].any()


def test_mapper_with_the_network_equals_cli_map(cli, tmp_path):
    """model=...: every frame labelled by the chain of `sonomap map` (color image at 320x240,
    geometric prior, 3-D position CRF): the same bytes as the CLI's map on the same frames."""
    shared = Path(os.environ.get("SONOMAP_SHARED") or Path(__file__).resolve().parents[3] / "shared")
    if not (shared / "models" / "mosaic_r3_scores.onnx").exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{shared}/models is missing (CI=true)")
        pytest.skip(f"{shared}/models not found: the network tests need ../shared")
    frames = 2
    out = tmp_path / "cli"
    run_cli(cli, "map", f"synthetic:office:{frames}", "--no-renders", "--resolution",
            str(RESOLUTION_M), "-o", str(out))
    mapper = sonomap.Mapper(resolution_m=RESOLUTION_M, model="default")
    assert mapper.labels.startswith("mosaic_r3_s4_scores on 320x240")
    for f in sonomap.open_dataset(f"synthetic:office:{frames}"):
        mapper.add_frame(f["depth"], f["color"], f["K"], f["pose"])
    built = mapper.finish()
    assert np.any(built.voxels()["material"] < 8)
    path = tmp_path / "python.smap"
    built.save(str(path))
    assert path.read_bytes() == (out / "map.smap").read_bytes()
    with pytest.raises(ValueError, match="labels: this Mapper labels frames with its network"):
        mapper.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])
    with pytest.raises(sonomap.Error, match='unknown model "nope"'):
        sonomap.Mapper(model="nope")
    config = tmp_path / "bad.yaml"
    config.write_text("perception:\n  crf_iterations: 1000\n")
    with pytest.raises(sonomap.Error, match="crf_iterations"):
        sonomap.Mapper(config=str(config))
