"""False alarms of the adequacy warnings on correct-model campaigns, one table per code.

Each campaign is drawn from a model the tool assumes (so any of these warnings on it is a false alarm),
read as the CLI reads it, and fitted by the joint fit (covariance intervals, free-h_c comparison on):

* ``paper_rubber_control``, ``no_adhesion_control``: the controls of ``tests/real_like.py``;
* every ``real_like.NULL_VARIANTS`` case (the case's shape with its defect turned off);
* ``simulated_paper``: ``reboundfit.simulate`` of ``sample_data/scenes/paper_campaign.toml`` (the paper's
  closed form, 1 mm + 3 % noise, two drops per height) with the noise seed varied.

For every campaign kind it prints, per code, how many of the N seeds raised it, the rate and its 95 %
Wilson upper limit; ``model_inadequate`` is split by the test that raised it (lack-of-fit F, residual
trend, free-h_c LR, χ²_red).  ``sigma from replicates`` is the share of fits whose σ came from the pure
error.  The alarm level of every test is p < 10⁻³ (``checks.ALARM_P``), so the expected rate of each
test on a correct model is ≤ 0.1 % per campaign (more only where the test is anticonservative).

    python benchmarks/false_alarms.py [--seeds 100] [--start 0] [--kinds paper_rubber_control ...]

Measured with ``--seeds 200`` (2026-12-21, 758 s on a loaded 2-core machine), campaigns raising each code:
lack of fit 2/200 on the paper-rubber control, 1/200 on case 4's null and 1/200 on the simulated scene
(all three made of pairs; 0, 0 and 1 since a lack of fit must also hold at σ_abs's upper limit from the
replicates), 0/200 on every other kind; alpha0_rate_dependent 1/200 on the talc-only
control and on case 3's null, 0 elsewhere; alpha0_inconsistent and unit_suspect 0 everywhere;
stuck_and_bounced 0 on every real_like kind and 156/200 on the simulated scene (its sticking threshold
scatters by 3 %, so pairs near h_c split: a fact of the data, not a false alarm); outlier (after its
per-row dof, 21:20 UTC): 3, 2, 1, 2, 15, 3, 2, 0, 3, 0, 4 of 200 in the order of ``kinds()`` (before:
5, 4, 2, 5, 18, 9, 3, 0, 6, 0, 13; case 3's null is read to 10 mm).  The README's table
"Replicates and adequacy" holds the same numbers; the small seeded subset is ``tests/test_fitting_replicates.py``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
import warnings
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import real_like  # noqa: E402

from reboundfit.campaign.read import as_sources, read_campaign  # noqa: E402
from reboundfit.diagnostics import CODES as ALL_CODES  # noqa: E402
from reboundfit.diagnostics import Diagnostic  # noqa: E402
from reboundfit.fitting.joint import fit_joint  # noqa: E402
from reboundfit.fitting.procedure import paper_procedure  # noqa: E402

#: The codes counted: every code of ``reboundfit.diagnostics.CODES`` (issue 18 item 10), the adequacy and
#: data warnings first; the notes (``*_note``, ``duplicate_rows``) are counted too but are not alarms.
CODES = tuple(
    dict.fromkeys(
        (
            "model_inadequate",
            "alpha0_rate_dependent",
            "alpha0_inconsistent",
            "stuck_and_bounced",
            "unit_suspect",
            *ALL_CODES,
        )
    )
)
#: Which test raised a model_inadequate, by the start of its message.
TESTS = {
    "lack-of-fit F test": "lack_of_fit",
    "residual-trend test": "residual_trend",
    "free-h_c likelihood-ratio test": "free_hc_lr",
    "chi2_red": "chi2_red",
}


def _scene() -> dict:
    with open(ROOT / "sample_data" / "scenes" / "paper_campaign.toml", "rb") as fh:
        return tomllib.load(fh)


def simulated_paper(seed: int) -> real_like.RealLike:
    """The paper-campaign scene simulated with noise seed ``seed`` (a correct closed-form campaign)."""
    import pandas as pd

    import reboundfit

    scene = _scene()
    scene["noise"]["seed"] = 1000 + int(seed)
    run = reboundfit.simulate(scene)
    d, c = run.drops, run.critical
    drops = pd.DataFrame(
        {
            "indenter": d["indenter"],
            "diameter_mm": d["diameter_m"] * 1e3,
            "mass_g": d["mass_kg"] * 1e3,
            "surface": d["surface"],
            "drop_height_mm": (d["drop_height_m"] * 1e3).round(6),
            "rebound_height_mm": (d["rebound_height_m"] * 1e3).round(6),
        }
    )
    critical = pd.DataFrame(
        {
            "indenter": c["indenter"],
            "diameter_mm": c["diameter_m"] * 1e3,
            "mass_g": c["mass_kg"] * 1e3,
            "critical_height_mm": (c["measured_critical_height_m"] * 1e3).round(6),
        }
    )
    return real_like.RealLike(
        "simulated_paper",
        drops,
        critical,
        {},
        forbid=real_like.FALSE_ALARMS,
        fit_options={"young_modulus": 0.89e6, "poisson": 0.5},
    )


def kinds() -> dict:
    """Campaign makers by name: seed -> RealLike, every one a correct-model campaign."""
    out = {
        "paper_rubber_control": real_like.paper_rubber_control,
        "no_adhesion_control": real_like.no_adhesion_control,
    }
    for name, kw in real_like.NULL_VARIANTS.items():
        out[f"null:{name}"] = lambda seed, _n=name, _kw=kw: real_like.CASES[_n](seed=seed, **_kw)
    out["simulated_paper"] = simulated_paper
    return out


def fired(campaign: real_like.RealLike) -> tuple[set[str], bool]:
    """The counted codes (model_inadequate split by test) one campaign raises, and whether σ came from replicates."""
    frames = [campaign.drops] + ([campaign.critical] if campaign.critical is not None else [])
    notes: list[Diagnostic] = []
    c = read_campaign(as_sources(frames, campaign.case), warnings=notes)
    opts = {k: v for k, v in campaign.fit_options.items() if k in ("young_modulus", "poisson")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_joint(c, intervals="covariance", **opts)
        proc = paper_procedure(c, **opts)  # procedure_n_mismatch, alpha0_conflict, procedure_note
    out: set[str] = set()
    for d in [*notes, *fit.warnings, *proc.diagnostics()]:
        if d.code not in CODES:
            continue
        out.add(d.code)
        if d.code == "model_inadequate":
            out.add(next((t for key, t in TESTS.items() if d.message.startswith(key)), "other"))
    return out, fit.error_model.get("source") == "replicates"


def wilson_upper(k: int, n: int, z: float = 1.959963984540054) -> float:
    """Upper end of the 95 % Wilson score interval of a rate k/n."""
    if n == 0:
        return 1.0
    p = k / n
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return min(1.0, (centre + spread) / (1 + z * z / n))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--kinds", nargs="*", default=None)
    args = ap.parse_args(argv)
    makers = kinds()
    names = args.kinds or list(makers)
    columns = [*CODES, *TESTS.values()]
    t_all = time.perf_counter()
    for name in names:
        t = time.perf_counter()
        counts: Counter[str] = Counter()
        from_replicates = 0
        seeds = range(args.start, args.start + args.seeds)
        for seed in seeds:
            codes, rep = fired(makers[name](seed))
            counts.update(codes)
            from_replicates += rep
        n = len(seeds)
        print(f"\n{name}: {n} seeds ({time.perf_counter() - t:.0f} s); sigma from replicates in {from_replicates}/{n}")
        print(f"  {'code':<24} {'fired':>7} {'rate':>7} {'95% up':>7}")
        for code in columns:
            k = counts[code]
            label = code if code in CODES else f"  by {code}"
            print(f"  {label:<24} {k:>3}/{n:<3} {k / n:>7.1%} {wilson_upper(k, n):>7.1%}")
    print(f"\ntotal {time.perf_counter() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
