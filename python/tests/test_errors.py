"""Library errors become sonomap.Error; bad arrays become TypeError / ValueError."""

import numpy as np
import pytest

import sonomap


def test_library_errors(tmp_path):
    assert issubclass(sonomap.Error, RuntimeError)
    missing = tmp_path / "missing.smap"
    with pytest.raises(sonomap.Error, match="missing.smap"):
        sonomap.load_map(str(missing))
    bad = tmp_path / "bad.smap"
    bad.write_bytes(b"SONOMAP\0garbage")
    with pytest.raises(sonomap.Error, match="bad.smap"):
        sonomap.load_map(str(bad))
    with pytest.raises(sonomap.Error):
        sonomap.open_dataset(str(tmp_path / "no-such-folder"))
    with pytest.raises(sonomap.Error):
        sonomap.Map(0.0)
    with pytest.raises(sonomap.Error):
        sonomap.Mapper(resolution_m=-1.0)
    with pytest.raises(sonomap.Error):
        sonomap.Map(0.1).save(str(tmp_path))  # a directory
    with pytest.raises(sonomap.Error, match="none.json"):
        sonomap.Map(0.1).acoustics(materials=str(tmp_path / "none.json"))


@pytest.fixture(scope="module")
def frame():
    return sonomap.open_dataset("synthetic:office:1")[0]


def test_bad_frames(frame):
    mapper = sonomap.Mapper()
    d, c, K, T, L = frame["depth"], frame["color"], frame["K"], frame["pose"], frame["labels"]
    with pytest.raises(TypeError, match="depth_m.*float32.*float64"):
        mapper.add_frame(d.astype(np.float64), c, K, T)
    with pytest.raises(TypeError, match="numpy array"):
        mapper.add_frame(d.tolist(), c, K, T)
    with pytest.raises(ValueError, match="depth_m.*shape"):
        mapper.add_frame(d[None], c, K, T)
    with pytest.raises(ValueError, match="C-contiguous"):
        mapper.add_frame(np.asfortranarray(d), c, K, T)
    with pytest.raises(ValueError, match="color.*shape"):
        mapper.add_frame(d, c[:-1], K, T)
    with pytest.raises(TypeError, match="color.*uint8"):
        mapper.add_frame(d, c.astype(np.float32), K, T)
    with pytest.raises(ValueError, match="labels.*shape"):
        mapper.add_frame(d, c, K, T, L[:, :-1])
    with pytest.raises(ValueError, match="K.*shape"):
        mapper.add_frame(d, c, K[:2], T)
    with pytest.raises(ValueError, match="K"):
        mapper.add_frame(d, c, np.zeros((3, 3)), T)
    nan_pose = T.copy()
    nan_pose[0, 3] = np.nan
    with pytest.raises(ValueError, match="T_world_sensor"):
        mapper.add_frame(d, c, K, nan_pose)
    skew = T.copy()
    skew[:3, :3] *= 2.0
    with pytest.raises(ValueError, match="T_world_sensor"):
        mapper.add_frame(d, c, K, skew)
    assert mapper.frames == 0 and mapper.map.observed_count == 0
    mapper.add_frame(d, c, K, T, L)  # still usable
    assert mapper.frames == 1


def test_bad_queries():
    m = sonomap.Map(0.1)
    with pytest.raises(ValueError, match="shape"):
        m.occupancy_at(np.zeros((4, 2)))
    with pytest.raises(TypeError):
        m.material_at("points")
    with pytest.raises(ValueError, match="NaN"):
        m.cast_ray([np.nan, 0, 0], [1, 0, 0], 1.0)
