"""Fixtures of the sonomap Python tests: the CLI (SONOMAP_CLI, set by ctest) and maps it writes."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

# The options both the CLI run and the Python Mapper use (the CLI's defaults, spelled out).
FRAMES = 5
DATASET = f"synthetic:office:{FRAMES}"
RESOLUTION_M = 0.05


def _cli() -> str:
    built = Path(__file__).resolve().parents[2] / "build" / "apps" / "sonomap" / "sonomap"
    path = os.environ.get("SONOMAP_CLI") or (str(built) if built.exists() else shutil.which("sonomap"))
    if not path or not Path(path).exists():
        if os.environ.get("CI") == "true":
            pytest.fail("SONOMAP_CLI is not set (CI=true): run the tests through ctest")
        pytest.skip("the sonomap CLI was not found: set SONOMAP_CLI (ctest does)")
    return path


@pytest.fixture(scope="session")
def cli() -> str:
    return _cli()


def run_cli(cli_path: str, *args: str) -> str:
    done = subprocess.run([cli_path, *args], capture_output=True, text=True, check=False)
    assert done.returncode == 0, f"sonomap {' '.join(args)} failed:\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="session")
def cli_map_dir(cli, tmp_path_factory) -> Path:
    """`sonomap map synthetic:office:5 --no-labels` (geometry, color and ground-truth categories)."""
    out = tmp_path_factory.mktemp("cli_map")
    run_cli(cli, "map", DATASET, "--no-labels", "--no-renders", "--resolution", str(RESOLUTION_M),
            "-o", str(out))
    assert (out / "map.smap").exists()
    return out


@pytest.fixture(scope="session")
def cli_map_path(cli_map_dir) -> Path:
    return cli_map_dir / "map.smap"
