"""Map.acoustics and sonomap.simulate against the CLI."""

import json

import numpy as np
import pytest

import sonomap
from conftest import DATASET, run_cli


def test_acoustics_equals_cli(cli, cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    report = m.acoustics()
    assert report == json.loads(run_cli(cli, "acoustics", "--json", str(cli_map_path)))
    assert report["volume_m3"] > 0
    assert len(report["rt60_sabine_s"]) == len(report["bands_hz"])
    warm = m.acoustics(temperature_c=30.0, envelope=False)
    assert warm == json.loads(
        run_cli(cli, "acoustics", "--json", "--temperature", "30", "--no-envelope", str(cli_map_path)))
    bare = m.acoustics(complete_objects=False)
    assert bare == json.loads(
        run_cli(cli, "acoustics", "--json", "--no-object-completion", str(cli_map_path)))


def test_simulate(cli, cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    ds = sonomap.open_dataset(DATASET)
    source = ds[0]["pose"][:3, 3]
    receiver = ds[4]["pose"][:3, 3]
    args = dict(rays=2000, order=1, duration_s=0.3, seed=3)
    r = sonomap.simulate(m, source, receiver, **args)
    assert len(r["impulse_responses"]) == 1
    ir = r["impulse_responses"][0]
    assert ir.dtype == np.float32 and ir.size > 0 and np.all(np.isfinite(ir))
    assert r["sample_rate_hz"] == 48000
    text = run_cli(cli, "simulate", str(cli_map_path), "--json", "--rays", "2000", "--order", "1",
                   "--duration", "0.3", "--seed", "3",
                   "--source", ",".join(map(repr, source.tolist())),
                   "--receiver", ",".join(map(repr, receiver.tolist())))
    cli_json = json.loads(text)
    cli_json.pop("reference", None)  # the CLI adds the analytic RT60 for comparison
    ours = {k: v for k, v in r.items() if k not in ("impulse_responses", "sample_rate_hz")}
    assert _strip_times(ours) == _strip_times(cli_json)


def _strip_times(d):
    """The JSON without wall-clock timings and rates (they differ run to run)."""
    if isinstance(d, dict):
        return {k: _strip_times(v) for k, v in d.items() if k not in ("seconds", "reflections_per_s")}
    if isinstance(d, list):
        return [_strip_times(v) for v in d]
    return d


def test_simulate_errors(cli_map_path):
    m = sonomap.load_map(str(cli_map_path))
    with pytest.raises(sonomap.Error, match="outside|occupied|source"):
        sonomap.simulate(m, [1e3, 1e3, 1e3], [0, 0, 1], rays=100, order=0, duration_s=0.1)
    with pytest.raises(ValueError):
        sonomap.simulate(m, [np.nan, 0, 0], [0, 0, 1], rays=100)


def test_trace_equals_cli(cli, cli_map_path):
    """sonomap.trace: the reflection path of `sonomap trace --json`, segment for segment."""
    m = sonomap.load_map(str(cli_map_path))
    origin = sonomap.open_dataset(DATASET)[0]["pose"][:3, 3]
    path = sonomap.trace(m, origin, (30.0, -10.0), bounces=4)
    assert 1 <= len(path) <= 5
    assert np.allclose(path[0]["start"], origin)
    assert path[0]["reflects"] and path[0]["material"]
    for a, b in zip(path, path[1:]):
        assert np.allclose(a["end"], b["start"])  # a path, segment after segment
        assert all(eb <= ea + 1e-12 for ea, eb in zip(a["energy"], b["energy"]))  # energy only falls
    cli_json = json.loads(run_cli(cli, "trace", str(cli_map_path), "--json", "--bounces", "4",
                                  "--from", ",".join(map(repr, origin.tolist())),
                                  "--direction", "30,-10"))
    assert len(cli_json["segments"]) == len(path)
    for ours, theirs in zip(path, cli_json["segments"]):
        assert {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in ours.items()} == theirs
    # The same direction as a vector gives the same path.
    az, el = np.radians(30.0), np.radians(-10.0)
    vector = [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
    assert np.allclose(sonomap.trace(m, origin, vector, bounces=4)[-1]["end"], path[-1]["end"])
    with pytest.raises(ValueError, match="direction"):
        sonomap.trace(m, origin, (30.0, 95.0))
    with pytest.raises(ValueError, match="origin"):
        sonomap.trace(m, [np.nan, 0, 0], (0.0, 0.0))
    with pytest.raises(sonomap.Error):
        sonomap.trace(m, [1e3, 1e3, 1e3], (0.0, 0.0))
