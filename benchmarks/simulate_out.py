"""What ``rebound simulate --out`` costs at 10⁵ drops: the scene with and without writing its files.

The scene is ``sample_data/scenes/paper_campaign.toml`` with every ``repeats`` set to ``--repeats``
(794 gives 100,044 drops); ``rebound simulate SCENE`` and ``rebound simulate SCENE --out DIR --force``
run as whole processes, alternating, ``--runs`` times each.  It prints the medians, the difference
(what ``--out`` adds; the target is ≤ 1 s) and the sizes of drops.csv and simulation.json.

    python benchmarks/simulate_out.py [--repeats 794] [--runs 9]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def wall(cmd: list[str]) -> float:
    """Wall time [s] of one whole process."""
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=794)
    ap.add_argument("--runs", type=int, default=9)
    a = ap.parse_args()
    text = (ROOT / "sample_data" / "scenes" / "paper_campaign.toml").read_text(encoding="utf-8")
    text = re.sub(r"(?m)^repeats\s*=\s*\d+", f"repeats = {a.repeats}", text)
    rebound = [sys.executable, "-m", "reboundfit"]
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.toml"
        scene.write_text(text, encoding="utf-8")
        out = Path(tmp) / "out"
        print(f"load average before {os.getloadavg()}")
        plain, written = [], []
        for i in range(a.runs):
            pair = [
                (plain, [*rebound, "simulate", str(scene)]),
                (written, [*rebound, "simulate", str(scene), "--out", str(out), "--force"]),
            ]
            for times, cmd in pair if i % 2 == 0 else pair[::-1]:
                times.append(wall(cmd))
        sizes = {p.name: p.stat().st_size for p in out.iterdir() if p.suffix in (".csv", ".json")}
        rows = sum(1 for _ in (out / "drops.csv").open(encoding="utf-8")) - 1 if (out / "drops.csv").exists() else None
    m0, m1 = statistics.median(plain), statistics.median(written)
    print(f"{rows} drops, {a.runs} runs each, alternating")
    print(f"rebound simulate SCENE           median {m0:.2f} s")
    print(f"rebound simulate SCENE --out DIR median {m1:.2f} s")
    print(f"--out adds {m1 - m0:.2f} s (target <= 1 s)")
    for name, size in sorted(sizes.items()):
        print(f"  {name}: {size / 1e6:.1f} MB")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
