"""sonomap.Map: load/save, counts, voxel arrays, queries, lifetime."""

import gc
import os
import pathlib
import re

import numpy as np
import pytest

import sonomap
from conftest import run_cli


def test_round_trip_is_byte_identical(cli_map_path, tmp_path):
    m = sonomap.load_map(str(cli_map_path))
    out = tmp_path / "copy.smap"
    m.save(str(out))
    assert out.read_bytes() == cli_map_path.read_bytes()
    again = sonomap.load_map(str(out))
    assert again.occupied_count == m.occupied_count
    assert again.resolution_m == m.resolution_m


def _info(cli, path):
    text = run_cli(cli, "info", str(path))
    res = float(re.search(r"resolution\s+([\d.]+) m", text).group(1))
    nums = re.search(r"voxels\s+(\d+) observed: (\d+) occupied, (\d+) free", text)
    b = re.search(r"bounds\s+\[([-\d.]+), ([-\d.]+), ([-\d.]+)\] \.\. \[([-\d.]+), ([-\d.]+), ([-\d.]+)\]", text)
    materials = {}
    for line in text.splitlines():
        mm = re.match(r"\s+(\w+)\s.*?(\d+) voxels \(", line)
        if mm:
            materials[mm.group(1)] = int(mm.group(2))
    return res, tuple(int(x) for x in nums.groups()), [float(x) for x in b.groups()], materials


def test_counts_and_bounds_match_info(cli, cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    res, (observed, occupied, free), bounds, materials = _info(cli, cli_map_path)
    assert m.resolution_m == pytest.approx(res, abs=1e-4)
    assert (m.observed_count, m.occupied_count, m.free_count) == (observed, occupied, free)
    b = m.bounds()
    assert np.allclose(b["min_m"], bounds[:3], atol=1e-3)
    assert np.allclose(b["max_m"], bounds[3:], atol=1e-3)
    v = m.voxels()
    names = ["wall", "floor", "ceiling", "window", "door", "furniture", "electronics", "chair"]
    got = {}
    for i, name in enumerate(names):
        n = int(np.count_nonzero(v["material"] == i))
        if n:
            got[name] = n
    n_unknown = int(np.count_nonzero(v["material"] == 255))
    if n_unknown:
        got["unknown"] = n_unknown
    assert got == materials


def test_voxel_arrays(cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    v = m.voxels()
    n = m.occupied_count
    assert n > 1000
    expected = {
        "centers": (np.float64, (n, 3)),
        "keys": (np.int32, (n, 3)),
        "log_odds": (np.float32, (n,)),
        "colors": (np.uint8, (n, 3)),
        "material": (np.uint8, (n,)),
        "confidence": (np.float32, (n,)),
        "histograms": (np.uint16, (n, 9)),
    }
    for name, (dtype, shape) in expected.items():
        assert v[name].dtype == dtype, name
        assert v[name].shape == shape, name
        assert v[name].flags["C_CONTIGUOUS"]
    res = m.resolution_m
    assert np.allclose(v["centers"], (v["keys"] + 0.5) * res)
    assert len({tuple(k) for k in v["keys"]}) == n  # distinct
    # Each row is the voxel at its center: the point queries (another code path) agree on all.
    assert np.allclose(m.occupancy_at(v["centers"]), 1 / (1 + np.exp(-v["log_odds"].astype(np.float64))), atol=1e-6)
    assert np.array_equal(m.material_at(v["centers"]), v["material"])
    assert np.all(v["log_odds"] > 0)  # occupied: above the 0.5 threshold
    # Material: arg-max of the known bins (lowest id on ties), 255 without known observations.
    known = v["histograms"][:, :8]
    want = np.where(known.max(axis=1) > 0, known.argmax(axis=1), 255).astype(np.uint8)
    assert np.array_equal(v["material"], want)
    total = v["histograms"].sum(axis=1)
    conf = np.where(want != 255, known.max(axis=1) / np.maximum(total, 1), 0.0)
    assert np.allclose(v["confidence"], conf, atol=1e-6)
    b = m.bounds()
    assert np.all(v["centers"] > np.array(b["min_m"])) and np.all(v["centers"] < np.array(b["max_m"]))
    # The synthetic office is colored and labelled (ground truth): most voxels have both.
    assert np.count_nonzero(v["colors"].any(axis=1)) > n // 2
    assert np.count_nonzero(v["material"] != 255) > n // 2


def test_queries(cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    v = m.voxels()
    centers = v["centers"][::97]
    occ = m.occupancy_at(centers)
    assert occ.dtype == np.float32 and occ.shape == (len(centers),)
    assert np.all(occ > 0.5)
    assert np.allclose(occ, 1 / (1 + np.exp(-v["log_odds"][::97].astype(np.float64))), atol=1e-6)
    assert np.array_equal(m.material_at(centers), v["material"][::97])
    far = np.array([[1e4, 1e4, 1e4], [np.nan, 0, 0]])
    assert np.all(np.isnan(m.occupancy_at(far)))
    assert np.all(m.material_at(far) == 255)
    assert m.occupancy_at(np.array([1e4, 0.0, 0.0])).shape == (1,)  # a single point


def test_cast_ray(cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    ds = sonomap.open_dataset("synthetic:office:5")
    pose = ds[0]["pose"]
    origin = pose[:3, 3]
    forward = pose[:3, 2]  # the optical axis
    hit = m.cast_ray(origin, forward, 20.0)
    assert hit is not None and hit.shape == (3,)
    assert m.occupancy_at(hit)[0] > 0.5
    # Every voxel before the hit along the ray is not occupied.
    dist = float(np.linalg.norm(hit - origin))
    steps = origin + np.outer(np.arange(0.0, dist - 2 * m.resolution_m, m.resolution_m / 4), forward)
    occ = m.occupancy_at(steps)
    assert not np.any(occ[~np.isnan(occ)] > 0.5)
    assert m.cast_ray(origin, forward, 0.01) is None
    assert m.cast_ray([1e4, 1e4, 1e4], [0, 0, 1], 5.0) is None
    with pytest.raises(ValueError):
        m.cast_ray(origin, [0, 0, 0], 1.0)


def test_a_released_result_area_is_refilled_completely(cli_map_path):
    # The next voxels() reuses the area of a released result (SpareArea): every element must be
    # written again, and a result still alive must never be reused under its arrays.
    m = sonomap.load_map(str(cli_map_path))
    first = m.voxels()
    reference = {k: a.copy() for k, a in first.items()}
    for a in first.values():
        a.fill(0xAB if a.dtype != np.float64 else -1.0)  # stale values a partial refill would show
    address = first["centers"].__array_interface__["data"][0]
    del first, a
    gc.collect()
    second = m.voxels()
    assert second["centers"].__array_interface__["data"][0] == address  # the released area
    for k, a in reference.items():
        assert np.array_equal(second[k], a), k
    third = m.voxels()  # the second is alive: another area
    assert third["centers"].__array_interface__["data"][0] != address
    for k, a in reference.items():
        assert np.array_equal(third[k], a), k


def test_arrays_outlive_the_map(cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    v = m.voxels()
    n = m.occupied_count
    first = v["centers"][:10].copy()
    del m
    gc.collect()
    garbage = [np.full((n, 3), 7.0) for _ in range(3)]  # reuse freed memory
    assert v["centers"].shape == (n, 3)
    assert np.array_equal(v["centers"][:10], first)
    del garbage
    # The seven arrays share one memory area (one allocation, one owner), writeable, and each
    # keeps it alive on its own.
    assert all(a.flags["WRITEABLE"] and a.flags["OWNDATA"] is False for a in v.values())
    assert len({id(a.base) for a in v.values()}) == 1
    material = v["material"]
    del v
    gc.collect()
    material[:] = 3
    assert np.all(material == 3)

    mapper = sonomap.Mapper()
    f = sonomap.open_dataset("synthetic:office:1")[0]
    mapper.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])
    built = mapper.finish()
    del mapper
    gc.collect()
    assert built.occupied_count > 0


def test_empty_map():
    m = sonomap.Map(0.1)
    assert m.resolution_m == 0.1
    assert m.occupied_count == 0 and m.bounds() == {}
    v = m.voxels()
    assert v["centers"].shape == (0, 3) and v["histograms"].shape == (0, 9)


def test_data_dir_of_the_build_tree_is_the_source_data():
    if os.environ.get("SONOMAP_DATA"):
        assert sonomap.data_dir() == os.environ["SONOMAP_DATA"]
        return
    repo_data = pathlib.Path(__file__).resolve().parents[2] / "data"
    assert pathlib.Path(sonomap.data_dir()).resolve() == repo_data
    assert (repo_data / "materials" / "materials.json").is_file()
