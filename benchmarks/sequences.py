"""Coverage of the bounce-sequence fit's intervals, beside the naive (h, h')-pairs fit.

Simulated campaigns (``reboundfit.simulation.closed_form.synthetic_sequences``): 3 indenters (ball2, ball3,
ball5) × 5 releases (2-30 h_c) × up to 8 bounces, with bounce-to-bounce variability σ_b (relative) and an
absolute reading error σ_r on every apex.  For each seed both fits run on the same sequences; the table is
the fraction of seeds whose 95 % interval holds the true α0, n and ⟨k·w⟩ (and the binomial standard error
of that fraction), the mean bias in units of the reported standard error, and the run time.

    python benchmarks/sequences.py --seeds 200 --sigma-r-mm 1 --sigma-b 0.02
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from reboundfit.fitting.sequence import fit_sequences
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import synthetic_sequences


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--sigma-b", type=float, default=0.02, help="bounce-to-bounce variability [1]")
    ap.add_argument("--sigma-r-mm", type=float, default=1.0, help="reading error of an apex [mm]")
    ap.add_argument("--every", type=int, default=25, help="print the table so far every this many seeds")
    args = ap.parse_args()
    truth = {"alpha0": PAPER.alpha0, "n": PAPER.n, "kw": PAPER.kw}
    hits = {m: {k: 0 for k in truth} for m in ("eiv", "naive")}
    z = {m: {k: [] for k in truth} for m in ("eiv", "naive")}
    failed = {"eiv": 0, "naive": 0}
    noted = {"eiv": 0, "naive": 0}  # fits with an `underdetermined` note (a σ at its bound): false alarms here
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        seq = synthetic_sequences(sigma_b=args.sigma_b, sigma_r=args.sigma_r_mm * 1e-3, seed=seed)
        for method, naive in (("eiv", False), ("naive", True)):
            fit = fit_sequences(seq, naive=naive)
            noted[method] += bool(fit.notes)
            for k, true in truth.items():
                p = fit.parameters[k]
                if p.value is None:
                    failed[method] += 1
                    continue
                hits[method][k] += p.low <= true <= p.high
                z[method][k].append((p.value - true) / p.stderr)
        if (seed + 1) % args.every == 0 or seed + 1 == args.seeds:
            _table(seed + 1, args, hits, z, failed, time.perf_counter() - t0)
            print(f"# fits with an underdetermined note: {noted}\n", flush=True)


def _table(n: int, args: argparse.Namespace, hits: dict, z: dict, failed: dict, seconds: float) -> None:
    """Print the coverage table of the first ``n`` seeds (flushed: a long run shows its progress)."""
    print(f"# {n} seeds, sigma_b = {args.sigma_b}, sigma_r = {args.sigma_r_mm} mm, load {os.getloadavg()[0]:.2f}")
    print(f"# {seconds:.0f} s in all; parameters left null: {failed}")
    print("| fit | parameter | coverage of the 95 % interval | mean of (estimate − truth)/stderr | its sd |")
    print("|---|---|---|---|---|")
    for method, label in (("eiv", "errors in variables"), ("naive", "naive (h, h') pairs")):
        for k in hits[method]:
            c = hits[method][k] / n
            se = math.sqrt(c * (1 - c) / n)
            zz = np.asarray(z[method][k])
            print(f"| {label} | {k} | {c:.3f} ± {se:.3f} | {zz.mean():+.2f} | {zz.std():.2f} |")
    print(flush=True)


if __name__ == "__main__":
    main()
