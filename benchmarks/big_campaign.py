"""``rebound fit --no-plots`` on big campaigns, against a hand-written pandas + least_squares script.

    .venv/bin/python benchmarks/big_campaign.py [--sizes 250,2500,25000,250000,1000000] [--repeats 3]

The campaign of each size is the sample's rows (``sample_data/synthetic_paper_campaign/drops.csv``)
repeated with jitter (seed 0): each copy's drop heights are scaled by 1 + 0.002·N(0,1) and its
rebound heights by 1 + 0.01·N(0,1) (clipped to stay at or below the drop height; a stuck drop stays
stuck), written with 5 significant digits; ``critical_heights.csv`` is the sample's.  The files are
made once into a temporary folder.

Each command runs as a whole process (``os.wait4`` gives its own peak RSS): the tool,
``rebound fit DROPS CRIT --out DIR --no-plots``, and ``benchmarks/big_campaign_script.py``, alternating,
``--repeats`` times each.  The table gives the median wall time and peak memory of both, the median of
the per-repeat time ratios (tool / the script run just after it) and the memory ratio, the growth
exponent of the tool's time and memory between successive sizes (d ln t / d ln N), and the size of
report.json and residuals.csv; then the median CPU time (user + system, from ``os.wait4``) of each and
the median of the per-repeat CPU ratios, which a shared machine's load inflates less than the wall
times, and the 1-minute load average after the size.  Targets (issue 10): at 250,000 drops the tool
within 3x the script's time and 2x its memory, report.json <= 20 MB; 1,000,000 drops well under a
minute; (issue 24) at 1,000,000 drops within 4x the script's time and 2x its memory.  The load average is printed:
other processes inflate every time.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"
SCRIPT = ROOT / "benchmarks" / "big_campaign_script.py"
REBOUND = [sys.executable, "-m", "reboundfit"]


def make_campaign(n_drops: int, folder: Path, seed: int = 0) -> tuple[Path, Path]:
    """Write a drops.csv of ``n_drops`` rows (the sample's, repeated with jitter) and the sample's critical heights."""
    lines = (SAMPLE / "drops.csv").read_text(encoding="utf-8").splitlines()
    header, rows = lines[0], [r.split(",") for r in lines[1:] if r.strip()]
    reps = -(-n_drops // len(rows))
    rng = np.random.default_rng(seed)
    name = np.tile(np.array([",".join(r[:4]) for r in rows], dtype=object), reps)[:n_drops]
    h = np.tile(np.array([float(r[4]) for r in rows]), reps)[:n_drops]
    hp = np.tile(np.array([float(r[5]) for r in rows]), reps)[:n_drops]
    first = np.arange(n_drops) < len(rows)  # the first copy is the sample itself
    h = np.where(first, h, h * (1.0 + 0.002 * rng.standard_normal(n_drops)))
    hp = np.where(first, hp, np.minimum(hp * (1.0 + 0.01 * rng.standard_normal(n_drops)), h))
    body = "\n".join(f"{a},{b:.5g},{c:.5g}" for a, b, c in zip(name, h, hp, strict=True))
    drops = folder / f"drops_{n_drops}.csv"
    drops.write_text(header + "\n" + body + "\n", encoding="utf-8")
    crit = folder / "critical_heights.csv"
    if not crit.exists():
        shutil.copy(SAMPLE / "critical_heights.csv", crit)
    return drops, crit


def run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, float]:
    """Wall time [s], peak RSS [MiB] and CPU time (user + system) [s] of one whole process."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t
    p.returncode = os.waitstatus_to_exitcode(status)
    err = p.stderr.read().decode() if p.stderr else ""
    if p.returncode != 0:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}\n{err}")
    return dt, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime  # Linux: KiB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="250,2500,25000,250000,1000000")
    ap.add_argument("--repeats", type=int, default=3, help="runs per command and size, interleaved (medians kept)")
    ap.add_argument("--no-script", action="store_true", help="skip the script baseline")
    args = ap.parse_args()
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    env = None
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}  ({os.cpu_count()} cores)")
    head = (
        f"{'drops':>9} | {'tool s':>7} {'MiB':>6} | {'script s':>8} {'MiB':>6} | {'t ratio':>7} {'m ratio':>7} |"
        f" {'exp t':>5} {'exp m':>5} | {'json MB':>7} {'resid MB':>8} | {'cpu s':>6} {'cpu s':>6} {'c ratio':>7}"
    )
    print(head)
    print("-" * len(head))
    prev = None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for n in sizes:
            drops, crit = make_campaign(n, folder)
            out = folder / f"out_{n}"
            tool, script = [], []
            # Interleaved, so that a change of load hits both sides; medians, not the best of each.
            for _ in range(args.repeats):
                shutil.rmtree(out, ignore_errors=True)
                tool.append(run([*REBOUND, "fit", str(drops), str(crit), "--out", str(out), "--no-plots"], env))
                if not args.no_script:
                    script.append(run([sys.executable, str(SCRIPT), str(drops), str(crit)]))
            t_tool, m_tool = statistics.median(t for t, _, _ in tool), statistics.median(m for _, m, _ in tool)
            c_tool = statistics.median(c for _, _, c in tool)
            if args.no_script:
                t_s = m_s = ratio = c_s = c_ratio = math.nan
            else:
                t_s, m_s = statistics.median(t for t, _, _ in script), statistics.median(m for _, m, _ in script)
                ratio = statistics.median(a[0] / b[0] for a, b in zip(tool, script, strict=True))
                c_s = statistics.median(c for _, _, c in script)
                c_ratio = statistics.median(a[2] / b[2] for a, b in zip(tool, script, strict=True))
            size = {
                f: (out / f).stat().st_size / 1e6 if (out / f).exists() else math.nan
                for f in ("report.json", "residuals.csv")
            }
            et = em = math.nan
            if prev is not None:
                dn = math.log(n / prev[0])
                et, em = math.log(t_tool / prev[1]) / dn, math.log(m_tool / prev[2]) / dn
            prev = (n, t_tool, m_tool)
            print(
                f"{n:>9} | {t_tool:>7.2f} {m_tool:>6.0f} | {t_s:>8.2f} {m_s:>6.0f} |"
                f" {ratio:>7.2f} {m_tool / m_s:>7.2f} |"
                f" {et:>5.2f} {em:>5.2f} | {size['report.json']:>7.2f} {size['residuals.csv']:>8.2f} |"
                f" {c_tool:>6.2f} {c_s:>6.2f} {c_ratio:>7.2f}  (load {os.getloadavg()[0]:.2f})",
                flush=True,
            )
            drops.unlink()
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
