"""Time ``rebound fit --model dynamics --no-plots`` against ``rebound fit --no-plots`` on the sample (prints a table).

Whole processes on the bundled sample (252 drops, 10 indenters, 10 measured h_c), alternating in one run
(closed form, dynamics on the numpy path, dynamics compiled when numba is installed, closed form, ...) so
that every case sees the same machine load.  Per round the ratio dynamics / closed form is taken of the
wall times and of the CPU times (user + sys of the child, less sensitive to the load); the table gives
their median and range over the rounds, with the load average before and after.  It also checks that
both paths print the same dynamics numbers (report.json at the report's precision).

    python benchmarks/dynamic_fit_speed.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall [s], CPU of the child [s]) of one whole process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _printed(report: Path) -> dict[str, str]:
    """The dynamics fit's numbers at the report's precision (4 significant digits, stderr 2)."""
    d = json.loads(report.read_text(encoding="utf-8"))["dynamics_fit"]
    out = {k: f"{p['value']:.4g} ± {p['stderr']:.2g}" for k, p in d["parameters"].items()}
    out.update({f"h_c {k}": f"{v * 1e3:.4g}" for k, v in d["critical_height_m"].items()})
    out["aic"] = f"{d['aic']:.4g}"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    rebound = shutil.which("rebound") or str(Path(sys.executable).with_name("rebound"))
    files = [str(SAMPLE / "drops.csv"), str(SAMPLE / "critical_heights.csv")]
    # numba is probed in a child: this folder's coverage.py would shadow the module numba imports
    probe = subprocess.run([sys.executable, "-c", "import numba"], cwd=ROOT, capture_output=True)
    paths = ["numpy", "auto"] if probe.returncode == 0 else ["numpy"]
    cases = {"closed form": ([], "numpy")}
    cases.update({f"dynamics ({'numba' if p == 'auto' else p})": (["--model", "dynamics"], p) for p in paths})
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    printed: dict[str, dict[str, str]] = {}
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds + 1):  # round 0 warms the caches (bytecode, numba's JIT cache) and is dropped
            for name, (extra, path) in cases.items():
                out = Path(tmp) / f"{r}-{len(times[name])}-{name.split()[0]}-{path}"
                env = dict(os.environ, REBOUNDFIT_KERNEL=path)
                t = _run([rebound, "fit", *files, "--no-plots", "-q", "-o", str(out), *extra], env)
                if r:
                    times[name].append(t)
                if extra:
                    printed[name] = _printed(out / "report.json")
    load1 = os.getloadavg()
    print(f"rebound fit on the sample, --no-plots, whole processes, {a.rounds} alternating rounds")
    loads = " ".join(f"{x:.2f}" for x in load0), " ".join(f"{x:.2f}" for x in load1)
    print(f"load average before {loads[0]}, after {loads[1]}")
    print(f"{'process':<20} {'wall median [s]':>15} {'cpu median [s]':>14} {'wall ratio':>18} {'cpu ratio':>18}")
    base = times["closed form"]
    for name, ts in times.items():
        wr = [w / b[0] for (w, _), b in zip(ts, base, strict=True)]
        cr = [c / b[1] for (_, c), b in zip(ts, base, strict=True)]
        print(
            f"{name:<20} {statistics.median(w for w, _ in ts):15.2f} {statistics.median(c for _, c in ts):14.2f} "
            f"{statistics.median(wr):6.2f} ({min(wr):.2f}-{max(wr):.2f}) {statistics.median(cr):6.2f} "
            f"({min(cr):.2f}-{max(cr):.2f})"
        )
    values = list(printed.values())
    same = all(v == values[0] for v in values)
    print("dynamics numbers at the printed precision: " + ("the same on every path" if same else "DIFFER"))
    for k, v in values[0].items():
        print(f"  {k}: {v}" + ("" if same else "  vs " + " / ".join(x[k] for x in values[1:])))


if __name__ == "__main__":
    main()
