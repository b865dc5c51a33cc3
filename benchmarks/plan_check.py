"""Does ``rebound plan`` keep its promise?  Predicted against simulated scatter, plan against naive (prints a table).

Three rubbers (a stiff lively one, the paper's, a soft sticky one), three indenters each, 60 drops, 10 mm to
1 m; for each criterion the planned and the naive design are simulated ``--campaigns`` times at the guess
with the stated noise and fitted by the joint fit (``reboundfit.plan.design``).

    python benchmarks/plan_check.py [--campaigns 200] [--seed 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from reboundfit.campaign.data import ErrorModel
from reboundfit.catalog import CATALOG
from reboundfit.params import PAPER, ParameterSet
from reboundfit.plan import PlanRequest, parse_criterion, plan_campaign
from reboundfit.plan.design import check_plan

CASES = (
    ("E 3 MPa, α0 0.8, n 0.3, kw 50; 3 %+0.5 mm", ParameterSet(3e6, 0.5, 0.8, 0.3, 1440.0, 50.0),
     ("ball1", "ball3", "ball6"), ErrorModel(0.5e-3, 0.03)),
    ("paper; 3 %+1 mm", PAPER, ("ball1", "ball3", "ball6"), ErrorModel(1e-3, 0.03)),
    ("E 0.5 MPa, α0 0.4, n 0.9, kw 20; 5 %+1 mm", ParameterSet(0.5e6, 0.5, 0.4, 0.9, 1440.0, 20.0),
     ("ball2", "ball4", "projectile4"), ErrorModel(1e-3, 0.05)),
)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaigns", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2)
    args = ap.parse_args()
    t0 = time.perf_counter()
    print("| rubber; noise | --optimise | design | σ(n) predicted | σ(n) simulated | simulated/predicted α0, n, kw |")
    print("|---|---|---|---|---|---|")
    for label, params, names, errors in CASES:
        for crit in ("n", "d-optimal"):
            req = PlanRequest(params, tuple(CATALOG[nm] for nm in names), 60, 0.01, 1.0, errors,
                              criterion=parse_criterion(crit))  # fmt: skip
            plan = plan_campaign(req)
            for which in ("plan", "naive"):
                p = plan if which == "plan" else replace(plan, design=plan.naive, predicted=plan.naive_stderr)
                c = check_plan(p, args.campaigns, seed=args.seed)
                r = c["ratio"]
                print(
                    f"| {label} ({', '.join(names)}) | {crit} | {which} | {c['predicted_stderr']['n']:.3g} | "
                    f"{c['empirical_stderr']['n']:.3g} | {r['alpha0']:.2f}, {r['n']:.2f}, {r['kw']:.2f} |"
                )
    print(f"\n{args.campaigns} campaigns per row, seed {args.seed}; {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
