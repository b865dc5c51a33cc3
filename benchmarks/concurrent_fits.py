"""Twenty concurrent fits on two cores stay correct (issue 20, item 4).

Fits the bundled sample campaign (``rebound sample-data``) once alone, then starts ``--fits`` (20)
``rebound fit … --out fit-<i>`` processes at once, into as many folders, and waits for all.  Checks
that every one exits 0 and writes a report.json whose numbers (everything but the provenance and the
step timings) are identical to the serial fit's, and that no temporary folder is left.  Prints the
wall time of the serial fit and of the 20 together (and their ratio), with the load (``uptime``).

Usage: ``python benchmarks/concurrent_fits.py [--fits 20]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = sys.executable


def uptime() -> str:
    """The load averages (1, 5, 15 min)."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def numbers(report: Path) -> dict:
    """A report.json without what differs between two runs of one fit: when, and how long each step took."""
    rep = json.loads(report.read_text(encoding="utf-8"))
    del rep["provenance"]
    rep.get("joint_fit", {}).pop("timing_s", None)
    return rep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fits", type=int, default=20)
    a = ap.parse_args()
    base = Path(tempfile.mkdtemp(prefix="concurrent-fits-"))
    try:
        data = base / "data"
        subprocess.run([PY, "-m", "reboundfit", "sample-data", str(data)], check=True, stdout=subprocess.DEVNULL)
        csvs = [str(data / "synthetic_paper_campaign" / f) for f in ("drops.csv", "critical_heights.csv")]
        cmd = [PY, "-m", "reboundfit", "fit", *csvs, "-q", "--out"]
        print(f"load before: {uptime()}; usable cores: {len(os.sched_getaffinity(0))}", flush=True)
        t = time.perf_counter()
        subprocess.run([*cmd, str(base / "serial")], check=True)
        serial = time.perf_counter() - t
        print(f"one fit alone: {serial:.1f} s (load {uptime()})", flush=True)
        t = time.perf_counter()
        procs = [subprocess.Popen([*cmd, str(base / f"fit-{i}")], stderr=subprocess.PIPE) for i in range(a.fits)]
        codes = [p.wait() for p in procs]
        together = time.perf_counter() - t
        print(f"load after: {uptime()}")
        expected = numbers(base / "serial" / "report.json")
        same = sum(c == 0 and numbers(base / f"fit-{i}" / "report.json") == expected for i, c in enumerate(codes))
        left = [p.name for p in base.iterdir() if p.name.startswith(".")]
        print(f"exit 0: {codes.count(0)}/{a.fits}; report.json numbers identical to the serial fit: {same}/{a.fits}")
        print(f"temporary folders left: {len(left)}")
        print(
            f"{a.fits} concurrent fits: {together:.1f} s wall ({together / a.fits:.2f} s a fit); one alone "
            f"{serial:.1f} s; ratio {together / serial:.1f} (the ideal on 2 cores: {a.fits / 2:.0f})"
        )
        if same != a.fits or left:
            sys.exit(1)
    finally:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
