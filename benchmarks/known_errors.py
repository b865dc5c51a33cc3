"""Coverage of the joint fit with known per-point reading errors (``rebound_height_sd_<unit>``, issue 19).

Two cells, each on the campaign of ``tests/test_known_errors.py`` (balls 2 and 4 and projectile 1 on the
clean surface at 0.6-12 h_c, one measured h_c each, six talc drops of ball 3 from 3 cm to 1 m, the
paper's rubber), every rebound with a known sd drawn uniform in 0.3-3 mm:

* ``known``: the rebounds drawn with the known sd only (no model noise).  Expected: χ²_red ≈ 1, the
  estimated σ_abs, σ_rel at (or near) their floors, the 95 % intervals of α0 and n covering the truth.
* ``both``: the known sd and a relative σ_rel = 5 % on top.  Expected: σ_rel recovered within its stated
  uncertainty (|σ̂_rel − 0.05| ≤ 1.96 stderr in ~95 % of seeds), α0 and n covered.

    python benchmarks/known_errors.py [--trials 200] [--intervals profile|covariance] [--jobs 1]

Prints, per cell: coverage of α0 and n (95 % intervals of ``fit_joint``), the median χ²_red and the
fraction of seeds with |χ²_red − 1| within 2 sd of its sampling spread sqrt(2/dof), how often each σ
component fell to its floor, σ_rel's coverage (``both``), and the warning codes raised (all false alarms,
the notes excepted).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from multiprocessing import Pool

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from test_known_errors import MATERIAL, with_known_sd

from reboundfit.fitting.joint import fit_joint
from reboundfit.params import PAPER

CELLS = {"known": 0.0, "both": 0.05}
NOTES = ("input_note", "procedure_note", "fit_note", "figure_note", "duplicate_rows")


def one(args: tuple[str, int, str]) -> dict:
    """Fit one seeded campaign of a cell; what the summary counts."""
    cell, seed, intervals = args
    c, _ = with_known_sd(seed, sigma_rel=CELLS[cell])
    fit = fit_joint(c, intervals=intervals, compare_free_hc=False, **MATERIAL)
    out = {"success": fit.success, "codes": sorted({w.code for w in fit.warnings} - set(NOTES))}
    for name in ("alpha0", "n"):
        p = fit.parameters[name]
        true = getattr(PAPER, name)
        out[name] = p.ci_low is not None and p.ci_high is not None and p.ci_low <= true <= p.ci_high
    dof = fit.chi2 / fit.chi2_red if fit.chi2_red else math.nan  # the dof the fit divides by
    out["chi2_red"] = fit.chi2_red
    out["chi2_ok"] = fit.chi2_red is not None and abs(fit.chi2_red - 1.0) <= 2.0 * math.sqrt(2.0 / dof)
    out["rebound_chi2"] = fit.chi2_blocks["talc"] + fit.chi2_blocks["clean"]
    out["n_rebounds"] = fit.error_model["n_rebounds"]
    em = fit.error_model
    out["abs_floor"] = not em["sigma_abs_m"]["fitted"] or em["sigma_abs_m"]["stderr"] is None
    out["rel_floor"] = not em["sigma_rel"]["fitted"] or em["sigma_rel"]["stderr"] is None
    rel, se = em["sigma_rel"]["value"], em["sigma_rel"]["stderr"]
    out["rel_covered"] = se is not None and abs(rel - CELLS[cell]) <= 1.96 * se
    out["rel"] = rel
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--intervals", default="profile", choices=("profile", "covariance"))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--cells", default="known,both")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f}; {a.trials} seeds per cell; intervals={a.intervals}")
    for cell in a.cells.split(","):
        t0 = time.perf_counter()
        jobs = [(cell, s, a.intervals) for s in range(a.trials)]
        if a.jobs > 1:
            with Pool(a.jobs) as pool:
                rows = pool.map(one, jobs)
        else:
            rows = [one(j) for j in jobs]
        n = len(rows)
        codes = Counter(c for r in rows for c in r["codes"])
        chi = [r["chi2_red"] for r in rows if r["chi2_red"] is not None]
        # the rebound heights' χ² summed over seeds, over their count less 3 physics parameters each
        reb = sum(r["rebound_chi2"] for r in rows) / sum(r["n_rebounds"] - 3 for r in rows)
        print(
            f"{cell}: converged {sum(r['success'] for r in rows)}/{n}; coverage alpha0 "
            f"{100 * np.mean([r['alpha0'] for r in rows]):.1f} %, n {100 * np.mean([r['n'] for r in rows]):.1f} %; "
            f"median chi2_red {np.median(chi):.3f}, pooled rebound chi2/(N-3) {reb:.3f}, "
            f"within 2 sd of 1 in {100 * np.mean([r['chi2_ok'] for r in rows]):.1f} %; "
            f"sigma_abs at floor {sum(r['abs_floor'] for r in rows)}/{n}, sigma_rel at floor "
            f"{sum(r['rel_floor'] for r in rows)}/{n}; median sigma_rel {np.median([r['rel'] for r in rows]):.4f}"
            + (f"; sigma_rel covered {100 * np.mean([r['rel_covered'] for r in rows]):.1f} %" if CELLS[cell] else "")
            + f"; alarms {dict(codes) or 'none'}; {time.perf_counter() - t0:.0f} s"
        )


if __name__ == "__main__":
    main()
