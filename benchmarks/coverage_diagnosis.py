"""Where the n intervals of the ``3x5`` coverage cell lose their level: the likelihood ratio of the true n.

For each seed of ``benchmarks/coverage.py``'s ``3x5`` design (balls 2, 4, 6 at 0.8-12 h_c, five talc
drops, no measured h_c, 1 mm + 3 %) it fits the campaign twice with ``fit_joint`` (covariance intervals,
no free-h_c variant), n free and n held at the truth, and records LR = Δ(−2 ln L) and the pull
(n̂ − n)/stderr.  Four modes:

* ``estimated``: the campaign as drawn, σ_abs and σ_rel estimated (LR from ``neg2_loglik``, σ profiled);
* ``known``: the campaign as drawn, σ fixed at the truth (1 mm + 3 %; LR from χ²);
* ``fresh``: the same drops (heights, indenters, which stuck), each rebound redrawn from the same model
  and noise with another generator, redrawn into (0, h) as the simulator does, σ fixed at the truth;
* ``fresh-untruncated``: as ``fresh`` without the redraw into (0, h) (a draw ≤ 0 becomes 10 µm).

With a correct model and σ known, LR is about χ²₁: mean 1, P(LR ≤ 3.84) = 95 %.

    python benchmarks/coverage_diagnosis.py [--seeds 0:150] [--modes estimated,known,fresh] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from multiprocessing import Pool

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

MODES = ("estimated", "known", "fresh", "fresh-untruncated")


def trial(args: tuple[str, int]) -> tuple[float, float]:
    """LR of the true n and the pull of n̂ for one seed in one mode."""
    import coverage as cv

    from reboundfit.campaign.data import ErrorModel
    from reboundfit.equations.heights import rebound_height
    from reboundfit.equations.model import indenter_critical_height
    from reboundfit.fitting.joint import fit_joint

    mode, seed = args
    c, truth = cv.DESIGNS["3x5"](seed)
    if mode.startswith("fresh"):
        d = c.drops
        hc = np.array([indenter_critical_height(c.indenters[nm], truth) for nm in d.indenter])
        talc = d.surface == "talc"
        bounce = ~talc & (d.rebound_height > 0)
        mean = np.where(talc, truth.alpha0 * d.drop_height, 0.0)
        mean[bounce] = rebound_height(d.drop_height[bounce], hc[bounce], truth.alpha0, truth.n)
        sig = np.hypot(1e-3, 0.03 * mean)
        rng = np.random.default_rng(777 + seed)
        y = mean + sig * rng.standard_normal(mean.shape)
        if mode == "fresh":
            for _ in range(200):
                bad = (talc | bounce) & ((y <= 0) | (y >= d.drop_height))
                if not bad.any():
                    break
                y[bad] = mean[bad] + sig[bad] * rng.standard_normal(int(bad.sum()))
        else:
            y = np.where((talc | bounce) & (y <= 0), 1e-5, y)
        c = replace(c, drops=replace(d, rebound_height=np.where(talc | bounce, y, 0.0)))
    kw: dict = dict(
        young_modulus=truth.young_modulus,
        poisson=truth.poisson,
        k=truth.k,
        compare_free_hc=False,
        intervals="covariance",
    )
    if mode != "estimated":
        kw.update(errors=ErrorModel(), error_model="fixed")
    free = fit_joint(c, **kw)
    held = fit_joint(c, fix={"n": truth.n}, **kw)
    if mode == "estimated":
        lr = held.neg2_loglik - free.neg2_loglik
    else:
        lr = held.chi2 - free.chi2
    return float(lr), float((free.value("n") - truth.n) / free.stderr("n"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:150", help="FIRST:STOP")
    ap.add_argument("--modes", default="estimated,known,fresh,fresh-untruncated")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    first, stop = (int(x) for x in a.seeds.split(":"))
    modes = [m for m in a.modes.split(",") if m]
    for m in modes:
        if m not in MODES:
            ap.error(f"--modes: unknown mode {m!r} (one of {', '.join(MODES)})")
    t0 = time.perf_counter()
    print(f"3x5, seeds {first}-{stop - 1}, fit_joint; load average before {os.getloadavg()}")
    print("| mode | seeds | mean LR | P(LR ≤ 3.84) | mean pull | sd pull |")
    print("|---|---:|---:|---:|---:|---:|")
    with Pool(a.jobs) as pool:
        for m in modes:
            rows = np.array(pool.map(trial, [(m, s) for s in range(first, stop)], chunksize=4))
            lr, pull = rows[:, 0], rows[:, 1]
            print(
                f"| {m} | {len(lr)} | {lr.mean():.2f} | {np.mean(lr <= 3.84):.1%} | {pull.mean():+.2f} | "
                f"{pull.std(ddof=1):.2f} |",
                flush=True,
            )
    print(f"time {time.perf_counter() - t0:.0f} s; load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
