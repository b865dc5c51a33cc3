"""Coverage of the temperature-series intervals, and the false alarms and power of temperature_inconsistent.

Each seed draws one series from ``tests/temperature_series.py`` (the closed form at 15, 25, 35, 45 °C,
T_ref = 30 °C, the universal WLF constants at T_g = −68 °C, α0 rising 0.58 → 0.70, balls 2, 4, 6 on the
clean surface with one measured h_c each, ball 4 on talc, 1 mm + 3 % noise) and fits it with
:func:`reboundfit.fitting.temperature.fit_temperature_series` (C1 and C2 fitted, or held at the truth
with ``--given``).  It prints, for n, ⟨k·w⟩_ref, C1, C2 and each α0, how often the 95 % interval holds
the truth (with its 95 % Wilson interval); how many correct-model series raised
``temperature_inconsistent`` (false alarms); and, with ``--power K``, how many of K series whose 25 °C
⟨k·w⟩ was scaled by 1.5 raised it.

    python benchmarks/temperature_series.py [--seeds 100] [--given] [--power 20]

Measured (2026-12-21, 100 seeds, load 5.6-6.9 on 2 cores): docs/temperature.md, "Measured coverage and false alarms".
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import temperature_series as ts

from reboundfit.equations.viscoelastic import celsius_to_kelvin
from reboundfit.fitting.temperature import fit_temperature_series


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Return the 95 % Wilson interval of a rate k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, c - h), min(1.0, c + h))


def one(seed: int, given: bool, kw_factor: dict[int, float] | None = None):
    """Fit one seeded series; return the fit."""
    tr = ts.truth()
    extra = {"c1": tr["c1"], "c2": tr["c2"]} if given else {}
    data = ts.series(seed, kw_factor=kw_factor)
    return fit_temperature_series(data, t_ref=celsius_to_kelvin(ts.T_REF_C), **extra)


def main() -> None:
    """Run the study and print the table."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--given", action="store_true", help="hold C1, C2 at the truth")
    ap.add_argument("--power", type=int, default=0, help="series with a broken 25 °C point")
    a = ap.parse_args()
    tr = ts.truth()
    names = ["n", "kw_ref"] + ([] if a.given else ["c1", "c2"])
    hits = {nm: 0 for nm in names + [f"alpha0@{t:g}" for t in ts.TEMPS_C]}
    counted = dict.fromkeys(hits, 0)
    alarms = 0
    min_p: list[float] = []
    t0 = time.time()
    for seed in range(a.seeds):
        fit = one(seed, a.given)
        for nm in names:
            p = fit.parameters[nm]
            if p.value is not None:
                counted[nm] += 1
                hits[nm] += p.ci_low <= tr[nm] <= p.ci_high
        for t, a0, p in zip(ts.TEMPS_C, ts.ALPHA0, fit.alpha0, strict=True):
            if p.value is not None:
                counted[f"alpha0@{t:g}"] += 1
                hits[f"alpha0@{t:g}"] += p.ci_low <= a0 <= p.ci_high
        alarms += "temperature_inconsistent" in fit.log.codes()
        min_p.append(min(r["p_value"] for r in fit.per_temperature))
        print(f"seed {seed}: min p {min_p[-1]:.3g}", file=sys.stderr, flush=True)
    print(f"{a.seeds} seeds, C1/C2 {'held at the truth' if a.given else 'fitted'}, {time.time() - t0:.0f} s")
    for nm in hits:
        lo, hi = wilson(hits[nm], counted[nm])
        print(f"  {nm:12s} coverage {hits[nm]}/{counted[nm]} = {hits[nm] / max(counted[nm], 1):.3f} "
              f"(95 % Wilson {lo:.3f} to {hi:.3f})")  # fmt: skip
    lo, hi = wilson(alarms, a.seeds)
    print(f"  temperature_inconsistent false alarms {alarms}/{a.seeds} (95 % Wilson up to {hi:.3f})")
    for level in (0.01, 0.001):
        k = sum(p < level / len(ts.TEMPS_C) for p in min_p)
        print(f"    at a family-wise level {level:g}: {k}/{a.seeds} (95 % Wilson up to {wilson(k, a.seeds)[1]:.3f})")
    if a.power:
        fired = sum(
            "temperature_inconsistent" in one(10_000 + s, a.given, {1: 1.5}).log.codes() for s in range(a.power)
        )
        print(f"  power: 25 °C ⟨k·w⟩ × 1.5 raised it in {fired}/{a.power}")


if __name__ == "__main__":
    main()
