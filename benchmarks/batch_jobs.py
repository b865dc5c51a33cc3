"""A batch on every core (issue 24, item 3): six samples with ``--jobs 2`` against ``--jobs 1``.

The bundled sample campaign (``rebound sample-data``) copied into six sample folders; each round runs
``rebound fit s1/ … s6/ --out …`` as a whole process once with ``--jobs 1`` and once with ``--jobs 2``,
alternating which goes first, so that load changes hit both alike.  Checks that every summary.csv is
identical (``--jobs`` must not change a number), and prints the load (``uptime``) before and after, each
run's wall time, the per-round ratios and their median (target: ``--jobs 2`` ≤ 0.7 × ``--jobs 1`` on two
cores).

Usage: ``python benchmarks/batch_jobs.py [--rounds 3] [--samples 6] [--jobs 2]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = sys.executable


def uptime() -> str:
    """The load averages (1, 5, 15 min)."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def wall(cmd: list[str]) -> float:
    """Wall time [s] of one whole process; its output discarded, a failure raised."""
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--samples", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    base = Path(tempfile.mkdtemp(prefix="batch-jobs-"))
    try:
        data = base / "data"
        subprocess.run([PY, "-m", "reboundfit", "sample-data", str(data)], check=True, stdout=subprocess.DEVNULL)
        folders = []
        for i in range(a.samples):
            folders.append(base / f"s{i + 1}")
            shutil.copytree(data / "synthetic_paper_campaign", folders[-1])
        print(f"load before: {uptime()}; usable cores: {len(os.sched_getaffinity(0))}")
        times: dict[int, list[float]] = {1: [], a.jobs: []}
        summaries = set()
        for r in range(a.rounds):
            order = (1, a.jobs) if r % 2 == 0 else (a.jobs, 1)
            for jobs in order:
                out = base / f"out-{r}-{jobs}"
                cmd = [PY, "-m", "reboundfit", "fit", *map(str, folders), "--out", str(out), "--jobs", str(jobs)]
                times[jobs].append(wall(cmd))
                summaries.add((out / "summary.csv").read_bytes())
                shutil.rmtree(out)
            print(f"round {r + 1}: --jobs 1 {times[1][-1]:.1f} s, --jobs {a.jobs} {times[a.jobs][-1]:.1f} s, "
                  f"ratio {times[a.jobs][-1] / times[1][-1]:.2f}  (load {uptime()})", flush=True)  # fmt: skip
        ratios = [t2 / t1 for t1, t2 in zip(times[1], times[a.jobs], strict=True)]
        print(f"load after: {uptime()}")
        print(f"summary.csv identical in all {2 * a.rounds} runs: {len(summaries) == 1}")
        print(
            f"{a.samples} samples: --jobs 1 median {statistics.median(times[1]):.1f} s, --jobs {a.jobs} median "
            f"{statistics.median(times[a.jobs]):.1f} s; ratio --jobs {a.jobs} / --jobs 1, median of {a.rounds} "
            f"rounds: {statistics.median(ratios):.2f} (target <= 0.70)"
        )
        if len(summaries) != 1:
            sys.exit(1)
    finally:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
