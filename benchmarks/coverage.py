"""Coverage of the joint fit's 95 % intervals, and the false-alarm rate of every warning code, on seeded
correct-model campaigns, with the estimated error model (the default of ``rebound fit``).

Two sets of cells (``--cells``):

* ``grid``: balls 2 and 4 and projectile 1 on the clean surface, seven drops each from 0.6 to 12 h_c, six
  talc drops of ball 3 from 3 cm to 1 m, with or without one measured h_c per indenter, for three rubbers
  (the paper's, a stiff lively one and a soft dead one) and four noise levels σ(h')² = σ_abs² + (σ_rel h')².
* ``issue18`` (the cells of issue 18 item 7 and 8), the paper's rubber: ``3x5`` (balls 2, 4, 6 at 0.8, 1.5,
  3, 6, 12 h_c, five talc drops of ball 3 from 5 cm to 1 m, no measured h_c, 1 mm + 3 %), ``3x5-relative``
  (the same with purely relative noise, 0 + 3 %), ``3x5-measured`` (with one measured h_c each) and
  ``crowded`` (balls 2, 3, 4 at 1.05-2 h_c, twice each, 1 mm + 3 %: many bounces of a few mm, where the
  simulator's truncation of h' into (0, h) shows).

Every campaign goes through ``run_fit`` (the whole ``rebound fit`` minus the files): a campaign counts as
covered for a parameter when its 95 % interval holds the truth; every warning code it raises is counted
(they are all false alarms: the campaigns follow the model).  ``sd/se`` is sd(n̂)/median stderr(n) (1 when
the stderr are right), ``pull`` the mean of (n̂ − n)/stderr (0 when n̂ is unbiased).

    python benchmarks/coverage.py [--trials 200] [--cells grid|issue18|all] [--only CELL,...] [--jobs 2]
        [--quick] [--seed0 0]

Hooks: a cell is a name in :data:`DESIGNS` mapped to ``seed -> (Campaign, ParameterSet)``; the Student-t
noise and rate-dependent α0 models being added elsewhere come in as more entries (a campaign drawn with
that noise or that α0(v), and the truth), with no other change here.  New warning codes are counted
automatically (every code of ``reboundfit.diagnostics.CODES`` but the notes).
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from multiprocessing import Pool

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))  # real_like

from reboundfit.campaign.data import Campaign, ErrorModel
from reboundfit.diagnostics import CODES
from reboundfit.params import PAPER, ParameterSet
from reboundfit.simulation.closed_form import synthetic_campaign

RUBBERS: dict[str, ParameterSet] = {
    "paper": PAPER,
    "stiff": replace(PAPER, young_modulus=3.0e6, alpha0=0.8, n=0.3, kw=80.0, name="stiff"),
    "soft": replace(PAPER, young_modulus=0.5e6, alpha0=0.4, n=0.9, kw=20.0, name="soft"),
}
#: Noise levels: (σ_rel, σ_abs [m]).
NOISE = {"1%+0.2mm": (0.01, 0.2e-3), "3%+0.5mm": (0.03, 0.5e-3), "5%+0.5mm": (0.05, 0.5e-3), "10%+1mm": (0.10, 1e-3)}
NAMES = ("alpha0", "n", "kw")
#: Codes that are notes, not alarms (not counted as false alarms).
NOTES = ("input_note", "procedure_note", "fit_note", "figure_note", "duplicate_rows")


def campaign(rubber: str, noise: str, critical: bool, seed: int) -> Campaign:
    """One seeded campaign of a grid configuration."""
    rel, ab = NOISE[noise]
    return synthetic_campaign(
        RUBBERS[rubber],
        ("ball2", "ball4", "projectile1"),
        talc_indenters=("ball3",),
        talc_heights=(0.03, 0.06, 0.12, 0.25, 0.5, 1.0),
        clean_factors=(0.6, 0.9, 1.5, 2.5, 4.0, 7.0, 12.0),
        measured_critical=critical,
        errors=ErrorModel(rebound_abs=ab, rebound_rel=rel),
        seed=seed,
    )


def _three_by_five(errors: ErrorModel, measured: bool) -> Callable[[int], tuple[Campaign, ParameterSet]]:
    def draw(seed: int) -> tuple[Campaign, ParameterSet]:
        c = synthetic_campaign(
            PAPER,
            ("ball2", "ball4", "ball6"),
            talc_indenters=("ball3",),
            talc_heights=(0.05, 0.1, 0.25, 0.5, 1.0),
            clean_factors=(0.8, 1.5, 3.0, 6.0, 12.0),
            measured_critical=measured,
            errors=errors,
            seed=seed,
        )
        return c, PAPER

    return draw


def _crowded(seed: int) -> tuple[Campaign, ParameterSet]:
    c = synthetic_campaign(
        PAPER,
        ("ball2", "ball3", "ball4"),
        talc_indenters=("ball3",),
        talc_heights=(0.05, 0.1, 0.25, 0.5, 1.0),
        clean_factors=(0.9, 1.05, 1.1, 1.2, 1.35, 1.5, 2.0),
        repeats=2,
        measured_critical=False,
        seed=seed,
    )
    return c, PAPER


def _student_noise(nu: float) -> Callable[[int], tuple[Campaign, ParameterSet]]:
    """``3x5`` with Student-t noise of ν dof (scaled to the sd of 1 mm + 3 %), redrawn into (0, h)."""
    from reboundfit.equations.heights import rebound_height
    from reboundfit.equations.model import indenter_critical_height

    def draw(seed: int) -> tuple[Campaign, ParameterSet]:
        c, truth = _three_by_five(ErrorModel(), False)(seed)
        d = c.drops
        hc = np.array([indenter_critical_height(c.indenters[nm], truth) for nm in d.indenter])
        talc = d.surface == "talc"
        mean = np.where(talc, truth.alpha0 * d.drop_height, 0.0)
        bounce = ~talc & (d.rebound_height > 0)
        mean[bounce] = rebound_height(d.drop_height[bounce], hc[bounce], truth.alpha0, truth.n)
        sigma = np.hypot(1e-3, 0.03 * mean) * math.sqrt((nu - 2.0) / nu)
        rng = np.random.default_rng(10_000 + seed)
        y = mean + sigma * rng.standard_t(nu, mean.shape)
        for _ in range(200):  # into (0, h), as synthetic_campaign does
            bad = (talc | bounce) & ((y <= 0) | (y >= d.drop_height))
            if not bad.any():
                break
            y[bad] = mean[bad] + sigma[bad] * rng.standard_t(nu, int(bad.sum()))
        y = np.where(talc | bounce, y, 0.0)
        return replace(c, drops=replace(d, rebound_height=y)), truth

    return draw


#: m of the rate-dependent cells: α0(v) = α0 (v/v_ref)^m, α0 0.58 at 20 mm (0.625 near the middle).
POWER_M = 0.1


def _power_alpha0(seed: int) -> tuple[Campaign, ParameterSet]:
    """``3x5`` on a rubber with α0(v) = α0 (v/v_ref)^m (tests/real_like.py's steel campaign, Eq 22 and
    h_c at α0(v)), 1 mm + 3 %, read to 0.01 mm; the truth's α0 is α0 at the fit's v_ref (the geometric
    mean talc speed)."""
    import real_like

    from reboundfit.campaign.read import as_sources, read_campaign

    rng = real_like._rng(seed, "coverage_power")
    talc_mm = (50.0, 100.0, 250.0, 500.0, 1000.0)
    a20 = 0.58

    def alpha0_of_h(h: np.ndarray) -> np.ndarray:
        return a20 * (np.asarray(h, dtype=float) / 20.0) ** (POWER_M / 2.0)

    rubber = {**real_like.PAPER_RUBBER, "kw": PAPER.kw, "n": PAPER.n}
    drops, _, _ = real_like._steel_campaign(
        rng,
        rubber=rubber,
        alpha0_of_h=alpha0_of_h,
        clean_balls=("ball2", "ball4", "ball6"),
        talc_balls=("ball3",),
        talc_heights_mm=talc_mm,
        clean_factors=(0.8, 1.5, 3.0, 6.0, 12.0),
        replicates=1,
        sigma_abs_mm=1.0,
        sigma_rel=0.03,
        resolution_mm=0.01,
        critical_repeats=0,
        critical_rel=0.03,
    )
    c = read_campaign(as_sources([drops], "drops"), warnings=[])
    h_ref = float(np.exp(np.mean(np.log(talc_mm))))
    truth = replace(PAPER, alpha0=float(alpha0_of_h(np.array([h_ref]))[0]), name="power")
    return c, truth


#: The issue-18 cells: name -> seed -> (campaign, truth).  Add a noise model or an α0(v) here.
DESIGNS: dict[str, Callable[[int], tuple[Campaign, ParameterSet]]] = {
    "3x5": _three_by_five(ErrorModel(), False),
    "3x5-relative": _three_by_five(ErrorModel(rebound_abs=0.0, rebound_rel=0.03), False),
    "3x5-measured": _three_by_five(ErrorModel(), True),
    "crowded": _crowded,
    "3x5-t4": _student_noise(4.0),
    "3x5-t4-student": _student_noise(4.0),
    "3x5-power": _power_alpha0,
}
#: The options of ``rebound fit`` a cell is fitted with (default: none).
OPTIONS: dict[str, dict] = {"3x5-t4-student": {"likelihood": "student_t"}, "3x5-power": {"alpha0_model": "power"}}
#: Truths beyond α0, n, ⟨k·w⟩ whose coverage a cell reports.
EXTRA_TRUTH: dict[str, dict[str, float]] = {"3x5-power": {"m": POWER_M}}


def _grid_design(rubber: str, noise: str, critical: bool) -> Callable[[int], tuple[Campaign, ParameterSet]]:
    return lambda seed: (campaign(rubber, noise, critical, seed), RUBBERS[rubber])


def trial(args: tuple[str, int]) -> dict:
    """One campaign of a cell: converged, covered per parameter, n̂ and its stderr, the warning codes."""
    from reboundfit.report.json_report import all_warnings
    from reboundfit.run.fit import run_fit

    cell, seed = args
    c, truth = cell_design(cell)(seed)
    res = run_fit(
        c,
        None,
        plots=False,
        files=["synthetic"],
        young_modulus=truth.young_modulus,
        poisson=truth.poisson,
        k=truth.k,
        **OPTIONS.get(cell, {}),
    )
    fit = res.joint
    hits = {}
    for name, true in [*((nm, getattr(truth, nm)) for nm in NAMES), *EXTRA_TRUTH.get(cell, {}).items()]:
        e = fit.parameters.get(name)
        hits[name] = bool(
            e is not None and e.ci_low is not None and e.ci_high is not None and e.ci_low <= true <= e.ci_high
        )
    codes = sorted({w.code for w in all_warnings(res)} - set(NOTES))
    return {
        "converged": bool(fit.success),
        "hits": hits,
        "n": fit.value("n"),
        "se_n": fit.stderr("n"),
        "truth_n": truth.n,
        "codes": codes,
    }


def cell_design(cell: str) -> Callable[[int], tuple[Campaign, ParameterSet]]:
    """The design of a cell: a :data:`DESIGNS` name or ``grid:rubber:noise:yes|no``."""
    if cell in DESIGNS:
        return DESIGNS[cell]
    _, rubber, noise, crit = cell.split(":")
    return _grid_design(rubber, noise, crit == "yes")


def summarise(rows: list[dict]) -> dict:
    """Coverage, sd/se and pull of n, and the fraction of campaigns raising each code."""
    n = len(rows)
    out = {
        "converged": sum(r["converged"] for r in rows) / n,
        "coverage": {nm: sum(r["hits"][nm] for r in rows) / n for nm in rows[0]["hits"]},
        "codes": {},
    }
    good = [r for r in rows if r["n"] is not None and r["se_n"]]
    if len(good) > 2:
        nh = np.array([r["n"] for r in good])
        se = np.array([r["se_n"] for r in good])
        tn = np.array([r["truth_n"] for r in good])
        out["sd_se"] = float(np.std(nh, ddof=1) / np.median(se))
        out["pull"] = float(np.mean((nh - tn) / se))
    for r in rows:
        for code in r["codes"]:
            out["codes"][code] = out["codes"].get(code, 0) + 1 / n
    return out


def run(
    cells: list[str], trials: int, jobs: int, seed0: int = 0, each: Callable[[str, dict], None] | None = None
) -> list[tuple[str, dict]]:
    """``[(cell, summary)]`` over ``trials`` seeds from ``seed0``; ``each(cell, summary)`` as each is done."""
    out = []
    with Pool(jobs) as pool:
        for cell in cells:
            rows = []
            # imap keeps the seeds' order (the summaries do not depend on it) and lets progress show
            for k, row in enumerate(pool.imap(trial, [(cell, s) for s in range(seed0, seed0 + trials)], chunksize=4)):
                rows.append(row)
                if (k + 1) % max(trials // 10, 1) == 0 or k + 1 == trials:
                    print(f"  {cell}: {k + 1}/{trials}", file=sys.stderr, flush=True)
            out.append((cell, summarise(rows)))
            if each is not None:
                each(*out[-1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed0", type=int, default=0)
    ap.add_argument("--cells", default="all", choices=("grid", "issue18", "all"))
    ap.add_argument("--quick", action="store_true", help="grid: the paper's rubber only")
    ap.add_argument("--only", default="", help="comma-separated cell names (e.g. 3x5,grid:paper:1%%+0.2mm:no)")
    a = ap.parse_args()
    rubbers = ("paper",) if a.quick else tuple(RUBBERS)
    cells = []
    if a.cells in ("issue18", "all"):
        cells += list(DESIGNS)
    if a.cells in ("grid", "all"):
        cells += [
            f"grid:{r}:{nz}:{'yes' if c else 'no'}" for r, nz, c in itertools.product(rubbers, NOISE, (True, False))
        ]
    if a.only:
        cells = [c for c in a.only.split(",") if c]
        for c in cells:
            if c not in DESIGNS and not (c.startswith("grid:") and len(c.split(":")) == 4):
                ap.error(f"--only: unknown cell {c!r}")
    t0 = time.perf_counter()
    rows = run(cells, a.trials, a.jobs, a.seed0, each=lambda cell, s: print(f"done {cell}: {s}", flush=True))
    load = os.getloadavg()
    alarms = [c for c in CODES if c not in NOTES]
    seen = [c for c in alarms if any(c in s["codes"] for _, s in rows)]
    print(
        f"{a.trials} campaigns per row (seeds {a.seed0}-{a.seed0 + a.trials - 1}), profile 95 % intervals, "
        f"estimated error model, {a.jobs} processes; false alarms: share of campaigns raising the code"
    )
    head = ["cell", "converged", "α0", "n", "⟨k·w⟩", "sd/se (n)", "pull (n)", *seen]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for cell, s in rows:
        cov = " | ".join(f"{100 * s['coverage'][nm]:.1f} %" + (" ✗" if s["coverage"][nm] < 0.9 else "") for nm in NAMES)
        extra = f"{s.get('sd_se', float('nan')):.2f} | {s.get('pull', float('nan')):+.2f}"
        more = [f"{nm} {100 * x:.1f} %" for nm, x in s["coverage"].items() if nm not in NAMES]
        extra += f" ({', '.join(more)})" if more else ""
        fa = " | ".join(f"{100 * s['codes'].get(c, 0.0):.1f} %" for c in seen)
        print(f"| {cell} | {100 * s['converged']:.1f} % | {cov} | {extra} |" + (f" {fa} |" if seen else ""))
    others = sorted(set(alarms) - set(seen))
    print(f"codes raised by none: {', '.join(others)}")
    print(f"time {time.perf_counter() - t0:.0f} s; load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}")


if __name__ == "__main__":
    main()
