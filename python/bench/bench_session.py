#!/usr/bin/python3
"""Mapping driven from Python against the CLI, on the same frames, in one script.

    PYTHONPATH=build/python python/bench/bench_session.py [dataset] [--frames N] [--cli PATH]

Runs `sonomap map <dataset> --frames 0:N` (the CLI's own wall time of the mapping loop, from its
"mapped ... in X s" line) and then sonomap.Session with the same config (the CLI's effective
config.yaml) fed from sonomap.open_dataset, timing first add_frame to finish(). Both read and
decode the frames inside the timed loop. Prints both times and the ratio (Python / CLI)."""

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sonomap

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("dataset", nargs="?", default=str(ROOT.parent / "shared/data/7scenes-redkitchen"))
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--cli", default=str(ROOT / "build/apps/sonomap/sonomap"))
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cli"
        done = subprocess.run(
            [args.cli, "map", args.dataset, "--frames", f"0:{args.frames}", "--no-renders", "-o", str(out)],
            capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        m = re.search(r"mapped (\d+) of \d+ frames \(\d+ points\) in ([0-9.]+) s", done.stdout)
        if not m:
            print("no 'mapped ... in X s' line in the CLI's output:\n" + done.stdout, file=sys.stderr)
            return 1
        cli_frames, cli_s = int(m.group(1)), float(m.group(2))

        session = sonomap.Session(config=str(out / "config.yaml"))
        dataset = sonomap.open_dataset(args.dataset)
        start = time.perf_counter()
        for position in range(args.frames):
            f = dataset[position]
            session.add_frame(f["depth"], f["color"], f["K"], f["pose"])
        built = session.finish()
        py_s = time.perf_counter() - start
        same = (Path(tmp) / "py.smap")
        built.save(str(same))
        identical = same.read_bytes() == (out / "map.smap").read_bytes()

    print(f"dataset {args.dataset}, {args.frames} frames, labels: {session.labels}")
    print(f"CLI    sonomap map    {cli_s:8.2f} s  {cli_frames / cli_s:6.2f} frames/s")
    print(f"Python Session        {py_s:8.2f} s  {args.frames / py_s:6.2f} frames/s")
    print(f"ratio Python / CLI    {py_s / cli_s:8.3f}   (maps byte-identical: {identical})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
