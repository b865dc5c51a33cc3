"""A batch on every core (issue 24, item 3): six samples with ``--jobs 2`` against ``--jobs 1``.

The bundled sample campaign (``rebound sample-data``) copied into six sample folders; each round runs
``rebound fit s1/ … s6/ --out …`` as a whole process once with ``--jobs 1`` and once with ``--jobs 2``,
alternating which goes first, so that load changes hit both alike.  Checks that every summary.csv is
identical (``--jobs`` must not change a number), and prints the load (``uptime``) before and after, each
run's wall time, the per-round ratios and their median (target: ``--jobs 2`` ≤ 0.7 × ``--jobs 1`` on two
cores); and each run's CPU time (user + sys of the process and the workers it waited for, ``os.wait4``),
which other processes on a busy machine do not inflate: their medians, and the lower bound on the
``--jobs J`` wall time on J idle cores that they imply (its CPU time / J, in units of the ``--jobs 1``
CPU time).

``--plan K`` times ``rebound plan … --check K --json`` (the worked example of docs/plan.md) the same way
instead, and checks that the check's numbers (all but its time) are identical.

Usage: ``python benchmarks/batch_jobs.py [--rounds 3] [--samples 6] [--jobs 2] [--plan K]``
"""

from __future__ import annotations

import argparse
import json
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


#: CPU time [s] (user + sys) of each timed process tree, by ``--jobs``: what a busy machine does not inflate.
CPU: dict[int, list[float]] = {}


def wall(cmd: list[str], jobs: int) -> tuple[float, str]:
    """Wall time [s] of one whole process and its stdout; its tree's CPU time into :data:`CPU`; a failure raised.

    The CPU time is ``os.wait4``'s: the process's own and that of the children it waited for (the workers).
    """
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    stdout = proc.stdout.read() if proc.stdout is not None else ""
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    CPU.setdefault(jobs, []).append(usage.ru_utime + usage.ru_stime)
    return elapsed, stdout


#: The worked example of docs/plan.md (its --check K appended).
PLAN = ["plan", "--indenters", "ball1,ball3,ball6", "--young-modulus", "3e6", "--guess", "alpha0=0.8",
        "--guess", "n=0.3", "--guess", "kw=50", "--drops", "60", "--min-height-mm", "10", "--max-height-mm",
        "1000", "--sigma-rel", "0.03", "--sigma-abs-mm", "0.5", "--seed", "1", "--json", "--check"]  # fmt: skip


def run_once(a: argparse.Namespace, folders: list[Path], out: Path, jobs: int) -> tuple[float, bytes]:
    """One timed run with ``--jobs jobs``: its wall time and what must not depend on ``--jobs``."""
    if a.plan:
        t, stdout = wall([PY, "-m", "reboundfit", *PLAN, str(a.plan), "--jobs", str(jobs)], jobs)
        check = json.loads(stdout)["check"]
        del check["time_s"]
        return t, json.dumps(check, sort_keys=True).encode()
    cmd = [PY, "-m", "reboundfit", "fit", *map(str, folders), "--out", str(out), "--jobs", str(jobs)]
    t, _ = wall(cmd, jobs)
    summary = (out / "summary.csv").read_bytes()
    shutil.rmtree(out)
    return t, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--samples", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--plan", type=int, default=0, help="time plan --check K instead of a batch")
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
                t, same = run_once(a, folders, base / f"out-{r}-{jobs}", jobs)
                times[jobs].append(t)
                summaries.add(same)
            print(f"round {r + 1}: --jobs 1 {times[1][-1]:.1f} s, --jobs {a.jobs} {times[a.jobs][-1]:.1f} s, "
                  f"ratio {times[a.jobs][-1] / times[1][-1]:.2f}; CPU (user+sys) --jobs 1 {CPU[1][-1]:.1f} s, "
                  f"--jobs {a.jobs} {CPU[a.jobs][-1]:.1f} s  (load {uptime()})", flush=True)  # fmt: skip
        ratios = [t2 / t1 for t1, t2 in zip(times[1], times[a.jobs], strict=True)]
        print(f"load after: {uptime()}")
        what = f"plan --check {a.plan} numbers" if a.plan else "summary.csv"
        print(f"{what} identical in all {2 * a.rounds} runs: {len(summaries) == 1}")
        label = f"plan --check {a.plan}" if a.plan else f"{a.samples} samples"
        print(
            f"{label}: --jobs 1 median {statistics.median(times[1]):.1f} s, --jobs {a.jobs} median "
            f"{statistics.median(times[a.jobs]):.1f} s; ratio --jobs {a.jobs} / --jobs 1, median of {a.rounds} "
            f"rounds: {statistics.median(ratios):.2f}" + ("" if a.plan else " (target <= 0.70)")
        )
        cpu1, cpu2 = statistics.median(CPU[1]), statistics.median(CPU[a.jobs])
        print(
            f"CPU time (user+sys of the process tree, os.wait4), medians: --jobs 1 {cpu1:.1f} s, --jobs {a.jobs} "
            f"{cpu2:.1f} s (ratio {cpu2 / cpu1:.2f}); the wall time --jobs {a.jobs} would take on {a.jobs} idle "
            f"cores, if the --jobs 1 run's CPU time were its wall time and the workers' extra CPU spread evenly: "
            f"at least {cpu2 / a.jobs:.1f} s = {cpu2 / a.jobs / cpu1:.2f} x --jobs 1"
        )
        if len(summaries) != 1:
            sys.exit(1)
    finally:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
