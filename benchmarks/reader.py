"""How fast the campaign reader is: a 250,000-drop file against a baseline reader, and a DataFrame against the file.

    .venv/bin/python benchmarks/reader.py [--drops 250000] [--repeats 7] [--baseline PYTHON]

The file is ``benchmarks/big_campaign.py``'s campaign (the sample's rows repeated with jitter, seed 0),
written once into a temporary folder.

1. **File vs baseline.**  ``read_campaign(file)`` is timed in a fresh process of this interpreter and of
   ``--baseline`` (another checkout's venv, e.g. ``/work/main/.venv/bin/python`` for the reader before
   pandas), alternating A B A B ... ``--repeats`` times; each process reads the file once untimed (the
   imports, the page cache) and reports the best of 3 timed reads.  Printed: the median of the
   per-pair ratios (this / baseline).  Target (issue 17): <= 0.3.
2. **DataFrame vs file.**  In one process, ``read_campaign`` of the file and of the same data as a
   DataFrame (``pandas.read_csv`` of the file, made before timing) alternate ``--repeats`` times.
   Printed: the median of the per-pair ratios (DataFrame / file).  Target: <= 1.3.

Both ratios are printed with the load average: other processes inflate every time, and a ratio of
alternating runs is what means something on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from big_campaign import make_campaign

TIMED = """
import sys, time
from reboundfit.campaign.read import read_campaign
p = sys.argv[1]
read_campaign(p)
best = float("inf")
for _ in range(3):
    t = time.perf_counter()
    read_campaign(p)
    best = min(best, time.perf_counter() - t)
print(best)
"""


def time_in(python: str, path: Path) -> float:
    """Best of 3 reads of ``path`` [s] in a fresh process of ``python``."""
    out = subprocess.run([python, "-c", TIMED, str(path)], capture_output=True, text=True, check=True, cwd="/")
    return float(out.stdout.strip().splitlines()[-1])


def frame_ratios(path: Path, repeats: int) -> list[float]:
    """Per-pair ratios (DataFrame / file) of ``read_campaign`` times, alternating."""
    import pandas as pd

    from reboundfit.campaign.read import FrameSource, read_campaign

    df = pd.read_csv(path)
    src = FrameSource("drops DataFrame", df)
    read_campaign(path), read_campaign(src)
    ratios = []
    for _ in range(repeats):
        t = time.perf_counter()
        read_campaign(path)
        t_file = time.perf_counter() - t
        t = time.perf_counter()
        read_campaign(src)
        ratios.append((time.perf_counter() - t) / t_file)
    return ratios


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drops", type=int, default=250_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--baseline", help="a Python whose reboundfit is the baseline reader (e.g. main's venv)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path, _crit = make_campaign(args.drops, Path(tmp))
        print(f"{args.drops} drops, {path.stat().st_size / 1e6:.1f} MB; load average {os.getloadavg()}")
        if args.baseline:
            pairs = []
            for _ in range(args.repeats):
                a, b = time_in(sys.executable, path), time_in(args.baseline, path)
                pairs.append((a, b))
            ratios = [a / b for a, b in pairs]
            print(
                f"file, this / baseline: median ratio {statistics.median(ratios):.2f} "
                f"(min {min(ratios):.2f}, max {max(ratios):.2f}); median times "
                f"{statistics.median(a for a, _ in pairs):.3f} s / {statistics.median(b for _, b in pairs):.3f} s"
            )
        fr = frame_ratios(path, args.repeats)
        print(f"DataFrame / file: median ratio {statistics.median(fr):.2f} (min {min(fr):.2f}, max {max(fr):.2f})")
        print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
