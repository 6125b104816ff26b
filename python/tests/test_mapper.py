"""sonomap.Mapper and open_dataset: the same map as `sonomap map` on the same frames."""

import numpy as np

import sonomap
from conftest import DATASET, FRAMES, RESOLUTION_M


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
