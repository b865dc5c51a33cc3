"""Where a parallel batch spends its wall time (issue 24, item 3): a timeline of the parent and each worker.

Runs ``rebound fit s1/ … sN/ --jobs J`` in this process (the CLI's own function, ``fit_folders``), with
the pool's executor wrapped so that each worker records when it was spawned (its process start time,
from ``/proc``), when its imports were done (its initializer ran) and when each sample started and
ended; the parent records its own stages (start-up, the pool's start, the first and last sample, the
summary and the comparison figure, the end).  Prints one line per event, in seconds since this
process started, then the idle time of each worker (what the parallel run loses).

Usage: ``python benchmarks/batch_timeline.py [--samples 6] [--jobs 2]`` (Linux: reads ``/proc``).
"""

from __future__ import annotations

import time

T0 = time.time()  # before any import of reboundfit

import argparse  # noqa: E402
import os  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402


def process_start(pid: int) -> float:
    """Return when process ``pid`` started [s since the epoch] (its age from ``/proc``, to 0.01 s)."""
    ticks = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
    up = float(Path("/proc/uptime").read_text().split()[0])
    return time.time() - (up - ticks / os.sysconf("SC_CLK_TCK"))


def timed(fn: Any, name: str, *args: Any, **kw: Any) -> tuple[Any, dict[str, float | int | str]]:
    """Run ``fn`` in a worker; the outcome and the worker's times (its spawn, imports done, this task)."""
    start, cpu = time.time(), time.process_time()
    out = fn(*args, **kw)
    return out, {"pid": os.getpid(), "spawn": process_start(os.getpid()), "ready": READY[0], "start": start,
                 "end": time.time(), "name": name, "cpu": time.process_time() - cpu, "ready_cpu": READY[1]}  # fmt: skip


READY = [0.0, 0.0]  # when the worker's initializer ended, and its CPU time [s] then


def init(*args: Any) -> None:
    """The worker's initializer: the pool's own, then the time it ended (the worker's imports done)."""
    from reboundfit.run import batch

    batch._worker_init(*args)
    READY[:] = time.time(), time.process_time()


class Timed:
    """An executor whose tasks report their worker's times (to ``events``)."""

    def __init__(self, pool: Any, events: list[dict[str, Any]]) -> None:
        self.pool, self.events = pool, events

    def submit(self, fn: Any, *args: Any, **kw: Any) -> Any:
        from concurrent.futures import Future

        outer: Future[Any] = Future()

        def unwrap(f: Future[Any]) -> None:
            if f.cancelled():
                outer.cancel()
            elif f.exception() is not None:
                outer.set_exception(f.exception())
            else:
                out, times = f.result()
                self.events.append(times)
                outer.set_result(out)

        self.pool.submit(timed, fn, getattr(args[0], "name", fn.__name__), *args, **kw).add_done_callback(unwrap)
        return outer

    def shutdown(self, *a: Any, **kw: Any) -> None:
        self.pool.shutdown(*a, **kw)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    base = Path(tempfile.mkdtemp(prefix="batch-timeline-"))
    marks: list[tuple[float, str]] = [(T0, "parent: process start (this script)")]
    try:
        subprocess.run([sys.executable, "-m", "reboundfit", "sample-data", str(base / "data")], check=True,
                       stdout=subprocess.DEVNULL)  # fmt: skip
        folders = [base / f"s{i + 1}" for i in range(a.samples)]
        for f in folders:
            shutil.copytree(base / "data" / "synthetic_paper_campaign", f)
        t_setup = time.time()
        marks.append((t_setup, "parent: sample folders made (the timeline starts here)"))
        from reboundfit.run import batch

        marks.append((time.time(), "parent: reboundfit.run.batch imported"))
        events: list[dict[str, Any]] = []
        made = batch.process_pool

        def pool(jobs: int, *args: Any) -> Any:
            marks.append((time.time(), f"parent: pool of {jobs} asked for"))
            p = made(jobs, *args)
            marks.append((time.time(), f"parent: pool of {jobs} made"))
            return Timed(p, events)

        from reboundfit.report import batch_summary, html

        names = [(batch_summary, "write_summary_csv"), (batch_summary, "render_summary_md"),
                 (html, "render_summary_html"), (batch, "_comparison"), (batch, "map_samples")]  # fmt: skip
        for module, name in names + ([(batch, "fit_sample")] if a.jobs == 1 else []):  # a pool's task pickles
            fn = getattr(module, name)

            def wrap(*args: Any, _fn: Any = fn, _name: str = name, **kw: Any) -> Any:
                what = f"{_name} {args[0].name}" if _name == "fit_sample" else _name
                marks.append((time.time(), f"parent: {what} begins"))
                out = _fn(*args, **kw)
                marks.append((time.time(), f"parent: {what} ends (parent CPU so far {time.process_time():.2f} s)"))
                return out

            setattr(module, name, wrap)
        batch.process_pool = pool  # type: ignore[assignment]
        batch._worker_init = init  # pickled by reference: the workers run this module's init
        from reboundfit.cli.app import main as rebound

        marks.append((time.time(), "parent: rebound fit … --jobs starts"))
        try:
            rebound(["fit", *map(str, folders), "--out", str(base / "out"), "--jobs", str(a.jobs), "--json"])
        except SystemExit as exc:
            if exc.code:
                raise
        marks.append((time.time(), f"parent: rebound fit returned (parent CPU {time.process_time():.2f} s)"))
    finally:
        shutil.rmtree(base, ignore_errors=True)
    rows = list(marks)
    for e in events:
        w = f"worker {e['pid']}"
        rows += [(e["spawn"], f"{w}: spawned"), (e["ready"], f"{w}: imports done (CPU {e['ready_cpu']:.2f} s)")]
        rows += [(e["start"], f"{w}: {e['name']} starts"), (e["end"], f"{w}: {e['name']} ends (CPU {e['cpu']:.2f} s)")]
    seen = set()
    for t, what in sorted(rows):
        if what not in seen:
            seen.add(what)
            print(f"{t - t_setup:7.2f} s  {what}")
    end = marks[-1][0]
    for pid in sorted({e["pid"] for e in events}):
        mine = [e for e in events if e["pid"] == pid]
        busy = sum(e["end"] - e["start"] for e in mine)
        first = min(e["start"] for e in mine) - t_setup
        print(f"worker {pid}: {len(mine)} samples, busy {busy:.2f} s, idle {end - t_setup - busy:.2f} s of "
              f"{end - t_setup:.2f} s (before its first sample {first:.2f} s)")  # fmt: skip
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
