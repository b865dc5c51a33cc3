"""A chosen temperature series (``rebound plan --temperature-range-c --n-temperatures``) against simulation.

Chooses K temperatures of a range for ball2, ball4, ball6 (the paper's rubber, 1 mm + 3 % noise, the
default hedged design at each temperature), prints the chosen and the evenly spaced sets with their predicted
σ, then simulates ``--series`` series of both plans from the closed-form model and fits each with the series
fit (its error model estimated, as a real run): the simulated σ of n, ⟨k·w⟩_ref (and C1, C2) beside the
prediction, so that the claimed gain of the choice is measured, not only predicted.

    python benchmarks/plan_temperature_choice.py [--series 20] [--fitted] [--range -20:30] [--k 4] [--drops 160]
        [--optimise n]

Measured (2026-12-21): docs/temperature.md, "Choosing the temperatures".
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from reboundfit.equations.viscoelastic import ZERO_CELSIUS
from reboundfit.plan.design import (
    build_request,
    candidate_temperatures,
    check_series,
    choose_temperatures,
    parse_criterion,
    plan_temperature_series,
)


def main() -> None:
    """Run the comparison and print it."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--series", type=int, default=20)
    ap.add_argument("--fitted", action="store_true", help="fit C1, C2 (default: held at T_g = -68 °C)")
    ap.add_argument("--range", default="-20:30")
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--drops", type=int, default=160)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--optimise", default=None, help="the choice's criterion, as rebound plan --optimise (d-optimal)")
    a = ap.parse_args()
    req, _ = build_request(indenters="ball2,ball4,ball6", drops=a.drops, min_height_mm=10.0, max_height_mm=1000.0,
                           guess=[], params_file=None, young_modulus=None, poisson=None, k=None, sigma_rel=0.03,
                           sigma_abs_mm=1.0, target=[], optimise="n", local=False, check=a.series,
                           grid_points=121)  # fmt: skip
    lo, hi = (float(x) + ZERO_CELSIUS for x in a.range.split(":"))
    t_g = None if a.fitted else -68.0 + ZERO_CELSIUS
    cands, notes = candidate_temperatures(lo + np.arange(round(hi - lo) + 1), t_g)
    t0 = time.perf_counter()
    crit = None if a.optimise is None else parse_criterion(a.optimise)
    sp = choose_temperatures(req, cands, a.k, t_g=t_g, notes=notes, criterion=crit)
    t_choose = time.perf_counter() - t0
    ch = sp.choice
    assert ch is not None
    even = plan_temperature_series(req, [t + ZERO_CELSIUS for t in ch["evenly_spaced_c"]], t_ref=sp.t_ref, t_g=t_g)
    print(f"load {os.getloadavg()[0]:.2f}; choice {t_choose:.1f} s over {len(cands)} candidates; {ch['criterion']}")
    for label, plan in (("evenly spaced", even), ("chosen", sp)):
        t1 = time.perf_counter()
        out = check_series(plan, a.series, a.seed)
        temps = ", ".join(f"{t - ZERO_CELSIUS:g}" for t in plan.temperatures)
        print(f"{label}: {temps} °C; {out['converged']}/{a.series} fitted in {time.perf_counter() - t1:.0f} s")
        for nm, pred in out["predicted_stderr"].items():
            sd = out["empirical_stderr"][nm]
            if pred is not None:
                sim = "n/a" if sd is None else f"{sd:.3g} (ratio {out['ratio'][nm]:.2f})"
                print(f"  {nm:7s} predicted {pred:.3g}  simulated {sim}  mean {out['mean'][nm]}")
    print(f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
