"""sonomap.Session: the mapping run of `sonomap map` (pipeline::MappingSession) fed from numpy."""

import math

import numpy as np
import pytest

import sonomap
from conftest import DATASET, FRAMES, RESOLUTION_M

GEOMETRY_ONLY = {"perception": {"enabled": False}, "map": {"resolution_m": RESOLUTION_M}}


def _feed(session, frames=None):
    for f in sonomap.open_dataset(DATASET if frames is None else f"synthetic:office:{frames}"):
        session.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])


def test_session_equals_cli_map_and_writes_its_outputs(cli_map_dir, tmp_path):
    session = sonomap.Session(**GEOMETRY_ONLY)
    assert session.labels is None
    _feed(session)
    assert session.frames == FRAMES
    built = session.finish()
    assert session.stats["frames_integrated"] == FRAMES and not session.stats["realtime"]
    path = tmp_path / "python.smap"
    built.save(str(path))
    assert path.read_bytes() == (cli_map_dir / "map.smap").read_bytes()
    files = session.write_outputs(str(tmp_path / "out"))
    assert "map.smap" in files and "config.yaml" in files and "acoustics.json" in files
    assert (tmp_path / "out" / "map.smap").read_bytes() == path.read_bytes()
    # The map outlives the session object that made it.
    del session
    assert built.stats()["occupied_voxels"] > 0


def test_realtime_session_without_drops_equals_the_offline_map(cli_map_path):
    session = sonomap.Session(realtime={"enabled": True, "sensor_rate_hz": 0}, **GEOMETRY_ONLY)
    _feed(session)
    built = session.finish()
    stats = session.stats
    assert stats["realtime"] and stats["frames_dropped"] == 0
    assert stats["frames_integrated"] == FRAMES
    a, b = built.voxels(), sonomap.load_map(str(cli_map_path)).voxels()
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_snapshot_while_mapping():
    session = sonomap.Session(**GEOMETRY_ONLY)
    assert session.snapshot().stats()["observed_voxels"] == 0
    frames = list(sonomap.open_dataset(DATASET))
    f = frames[0]
    session.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])
    f = frames[1]
    session.add_frame(f["depth"], f["color"], f["K"], f["pose"], f["labels"])
    early = session.snapshot().stats()["observed_voxels"]
    assert early > 0
    final = session.finish().stats()["observed_voxels"]
    assert early <= final


def test_config_file_dict_and_keywords(tmp_path):
    config = tmp_path / "run.yaml"
    config.write_text("map:\n  resolution_m: 0.2\n  max_range_m: 3.0\nperception:\n  enabled: false\n")
    from_file = sonomap.Session(config=str(config))
    assert "resolution_m: 0.2" in from_file.config and "max_range_m: 3" in from_file.config
    # Keywords win over the config key by key; the other keys of the section stay.
    both = sonomap.Session(config=str(config), map={"resolution_m": 0.1})
    assert "resolution_m: 0.1" in both.config and "max_range_m: 3" in both.config
    from_dict = sonomap.Session(config={"map": {"resolution_m": 0.25}, "perception": {"enabled": False}})
    assert "resolution_m: 0.25" in from_dict.config


def test_session_errors():
    with pytest.raises(sonomap.Error, match="resolution"):
        sonomap.Session(map={"resolution_m": -1.0}, perception={"enabled": False})
    with pytest.raises(sonomap.Error, match="nope"):
        sonomap.Session(nope={"x": 1})
    with pytest.raises(sonomap.Error, match="run.yaml"):
        sonomap.Session(config="/nonexistent/run.yaml")
    session = sonomap.Session(**GEOMETRY_ONLY)
    f = sonomap.open_dataset(DATASET)[0]
    pose = f["pose"].copy()
    pose[0, 3] = math.nan
    with pytest.raises(ValueError, match="T_world_sensor"):
        session.add_frame(f["depth"], f["color"], f["K"], pose)
    with pytest.raises(TypeError, match="depth_m: expected dtype float32"):
        session.add_frame(f["depth"].astype(np.float64), f["color"], f["K"], f["pose"])
    # A wrong pose (a 1 km jump) stops the run: later frames and finish() say why.
    session.add_frame(f["depth"], f["color"], f["K"], f["pose"])
    jump = f["pose"].copy()
    jump[0, 3] += 1000.0
    with pytest.raises(sonomap.Error, match="the sensor moved"):
        session.add_frame(f["depth"], f["color"], f["K"], jump)
    with pytest.raises(sonomap.Error, match="the sensor moved"):
        session.add_frame(f["depth"], f["color"], f["K"], f["pose"])
    with pytest.raises(sonomap.Error, match="the sensor moved"):
        session.finish()
    done = sonomap.Session(**GEOMETRY_ONLY)
    done.finish()
    with pytest.raises(sonomap.Error, match="after finish"):
        done.add_frame(f["depth"], f["color"], f["K"], f["pose"])
    with pytest.raises(sonomap.Error, match="before finish"):
        sonomap.Session(**GEOMETRY_ONLY).write_outputs("/tmp/never")
