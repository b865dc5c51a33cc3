"""Benchmark: the false-alarm rate and the power of the joint fit's adhesion verdict.

The verdict (:func:`reboundfit.fitting.joint.with_adhesion_verdict`) tests the adhesive model (Eq 22,
h_c > 0) against h' = α0·h by a likelihood ratio referred to the χ̄² mixture, and declares adhesion at
p < ``ADHESION_P`` (0.01).  n is not identified under the null (Davies' problem), so the mixture's level
is not trusted: this script measures it.

* False alarms: campaigns with no adhesion whose drops are entered as ``clean`` (so the adhesive model is
  fitted), each seed drawn afresh: ``golf`` (tests/real_like.py case 1, golf ball on marble, 40 drops at
  0.8-1.1 m), ``marbles`` (case 8, video-tracked marbles on paper), and ``steel`` (Table I balls 3 and 6
  on a rubber without adhesion: talc and clean runs at 2 cm-1 m, h' = 0.625 h, 1.5 % + 0.3 mm scatter).
  The rate is the fraction of seeds whose verdict is ``adhesion`` (a 95 % Wilson interval beside it), and
  the fraction with p below 0.05 and 0.001 shows how the χ̄² p is distributed.
* Power: adhesive campaigns near the detection limit, bounces only (no stuck drop, no measured h_c, so
  the verdict rests on the test): ``steel hc=H``, the ``steel`` layout on the paper's rubber (n = 0.55)
  with ⟨k·w⟩ scaled so that ball 3's h_c is H mm (every drop far above it); and ``golf hc=H``, the
  golf-ball layout with Eq 22 and h_c = H mm (n = 0.55).

Each fit is ``fit_joint`` with ``intervals="covariance"`` and no free-h_c variant: the verdict depends
only on the two fits' maxima, not on the intervals.

    python benchmarks/adhesion_verdict.py [--seeds 200] [--power-seeds 50] [--level 0.01]

Measured (2026-12-21, this code, the defaults; 2 shared cores, so the seconds are not a timing)::

    no adhesion (false alarms)
    campaign       seeds  adhesion  95 % interval    p<0.05 p<0.001 untested       s
    golf             200     0.000  [0.000, 0.019]    0.010   0.000       0   658.6
    marbles          200     0.005  [0.001, 0.028]    0.025   0.000       0   595.0
    steel            200     0.010  [0.003, 0.036]    0.025   0.000       0   187.7

    adhesion, bounces only (power)
    steel hc=0.001    50     0.080  [0.032, 0.188]    0.220   0.000       0    42.7
    steel hc=0.01     50     0.760  [0.626, 0.857]    0.880   0.480       0    43.6
    steel hc=0.1      50     1.000  [0.929, 1.000]    1.000   1.000       0    31.8
    steel hc=1        50     1.000  [0.929, 1.000]    1.000   1.000       0    50.0
    golf hc=1         50     0.260  [0.159, 0.396]    0.480   0.080       0   154.8
    golf hc=2         50     0.640  [0.501, 0.759]    0.820   0.380       0   168.1
    golf hc=5         50     0.900  [0.786, 0.957]    1.000   0.720       0   161.1
    golf hc=10        50     1.000  [0.929, 1.000]    1.000   0.980       0   117.6

Rate-dependent α0 (``steel rising``, ``real_like.rising_no_adhesion``: no adhesion, α0 rising 0.48 -> 0.60):
35 of 40 seeds declared adhesive against the constant null alone (before), 0 of 100 now with a constant α0
(``alpha0_rate_dependent`` fires and the test is redone with α0(v)), 0 of 50 with ``--alpha0 power``.  With
``--alpha0 power`` throughout: golf 0/50 (27 not tested: α0(v) and h_c not identified at 0.8-1.1 m),
marbles 0/50 (21 not tested), steel 0/50; power (20 seeds) steel 5 / 65 / 100 / 100 % at hc = 0.001-1 mm,
golf 0 % at every h_c (1-10 mm: α0(v) and h_c cannot be told apart at 0.8-1.1 m; docs/coverage.md).

So at p < 0.01 the χ̄² mixture keeps its level on these shapes despite n being unidentified under the
null (the fraction below 0.05 is at most 2.5 %); the level 0.01 costs power only near the limit.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import real_like

from reboundfit.campaign.read import as_sources, read_campaign
from reboundfit.fitting.joint import ADHESION_P, fit_joint


def steel_null(seed: int) -> real_like.RealLike:
    """Balls 3 and 6 on a rubber with no adhesion, talc and clean alike: h' = 0.625 h."""
    rng = real_like._rng(seed, "steel_null")
    rows: list = []
    heights = (20, 50, 100, 200, 350, 500, 750, 1000)
    for surface in ("talc", "clean"):
        for name in ("ball3", "ball6"):
            h = real_like._grid(heights, 2)
            hp = real_like._draw_rebounds(rng, h, 0.625 * h, 0.3, 0.015, 0.1)
            rows += real_like._rows(name, real_like.TABLE_I[name], surface, h, hp)
    rubber = real_like.PAPER_RUBBER
    return real_like.RealLike(
        "steel_null",
        real_like._frame(rows),
        None,
        {"adhesion": False},
        fit_options={"young_modulus": rubber["young_modulus"], "poisson": rubber["poisson"]},
    )


def steel_adhesive(hc3_mm: float) -> Callable[[int], real_like.RealLike]:
    """The paper's rubber with ⟨k·w⟩ scaled so that ball 3's h_c (Eq 17) is ``hc3_mm``; balls 3 and 6,
    talc and clean runs at 2 cm-1 m (two drops per height), 1.5 % + 0.3 mm scatter read to 0.1 mm."""

    def make(seed: int) -> real_like.RealLike:
        rng = real_like._rng(seed, f"steel_adhesive_{hc3_mm:g}")
        rubber = dict(real_like.PAPER_RUBBER)
        mat = {"young_modulus": rubber["young_modulus"], "poisson": rubber["poisson"]}
        d3, m3 = real_like.TABLE_I["ball3"]
        hc_paper = real_like.critical_height_m(d3, m3, alpha0=0.625, n=0.55, kw=rubber["kw"], **mat)
        kw = rubber["kw"] * (hc3_mm * 1e-3 / hc_paper) ** ((6.0 - 3.0 * 0.55) / 10.0)  # h_c ∝ kw^(10/(6-3n))
        rows: list = []
        for surface in ("talc", "clean"):
            for name in ("ball3", "ball6"):
                d, m = real_like.TABLE_I[name]
                h = real_like._grid((20, 50, 100, 200, 350, 500, 750, 1000), 2)
                if surface == "talc":
                    mean = 0.625 * h
                else:
                    hc = real_like.critical_height_m(d, m, alpha0=0.625, n=0.55, kw=kw, **mat)
                    mean = real_like.eq22_m(h * 1e-3, hc, 0.625, 0.55) * 1e3
                hp = real_like._draw_rebounds(rng, h, mean, 0.3, 0.015, 0.1)
                rows += real_like._rows(name, (d, m), surface, h, hp)
        return real_like.RealLike(f"steel_hc{hc3_mm:g}", real_like._frame(rows), None, {"kw": kw}, fit_options=mat)

    return make


def golf_adhesive(hc_mm: float) -> Callable[[int], real_like.RealLike]:
    """The golf-ball layout (0.8-1.1 m, ten drops per height, 0.8 % scatter, read to the mm), Eq 22 with h_c."""

    def make(seed: int) -> real_like.RealLike:
        rng = real_like._rng(seed, f"golf_adhesive_{hc_mm:g}")
        h = real_like._grid((800, 900, 1000, 1100), 10)
        mean = real_like.eq22_m(h * 1e-3, hc_mm * 1e-3, 0.795, 0.55) * 1e3
        hp = real_like._draw_rebounds(rng, h, mean, 0.0, 0.008, 1.0)
        drops = real_like._frame(real_like._rows("golf", real_like.EVERYDAY["golf"], "clean", h, hp))
        return real_like.RealLike(f"golf_hc{hc_mm:g}", drops, None, {"h_c_mm": hc_mm})

    return make


def verdict(c: real_like.RealLike, level: float, alpha0_model: str = "constant") -> tuple[str, float | None]:
    """The verdict and p of one campaign, fitted with ``alpha0_model`` (the null model follows it)."""
    sources = as_sources([c.drops], "drops") + (as_sources([c.critical], "critical") if c.critical is not None else [])
    camp = read_campaign(sources, warnings=[])
    fit = fit_joint(
        camp,
        intervals="covariance",
        compare_free_hc=False,
        adhesion_level=level,
        alpha0_model=alpha0_model,
        **c.fit_options,
    )
    return fit.adhesion.verdict, fit.adhesion.p_value


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson interval of a binomial proportion k/n."""
    if n == 0:
        return (math.nan, math.nan)
    z = 1.959963984540054
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def row(
    name: str, make: Callable[[int], real_like.RealLike], seeds: int, level: float, alpha0_model: str = "constant"
) -> None:
    t = time.perf_counter()
    verdicts, ps = [], []
    for s in range(seeds):
        v, p = verdict(make(s), level, alpha0_model)
        verdicts.append(v)
        ps.append(np.nan if p is None else p)
    ps_a = np.array(ps)
    k = sum(v == "adhesion" for v in verdicts)
    lo, hi = wilson(k, seeds)
    other = sum(v not in ("adhesion", "no_adhesion") for v in verdicts)
    print(
        f"{name:<14} {seeds:>5} {k / seeds:>9.3f}  [{lo:.3f}, {hi:.3f}]  {np.mean(ps_a < 0.05):>7.3f} "
        f"{np.mean(ps_a < 0.001):>7.3f} {other:>7d} {time.perf_counter() - t:>7.1f}",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200, help="seeds per no-adhesion shape")
    ap.add_argument("--power-seeds", type=int, default=50, help="seeds per adhesive campaign")
    ap.add_argument("--level", type=float, default=ADHESION_P, help="p below which adhesion is declared")
    ap.add_argument("--alpha0", default="constant", choices=("constant", "power"), help="the fits' alpha0 model")
    ap.add_argument("--rising-only", action="store_true", help="only the rate-dependent alpha0 rows")
    args = ap.parse_args(argv)
    head = f"{'campaign':<14} {'seeds':>5} {'adhesion':>9}  {'95 % interval':<14}  {'p<0.05':>7} {'p<0.001':>7} "
    head += f"{'untested':>7} {'s':>7}"
    a0 = args.alpha0
    print(f"adhesion verdict at p < {args.level:g}, alpha0 {a0}: fraction of seeds declared adhesive")
    print("\nno adhesion, alpha0(v) rising 0.48 -> 0.60 over 2 cm-1 m (false alarms)")
    print(head)
    row("steel rising", lambda s: real_like.rising_no_adhesion(seed=s), args.seeds, args.level, a0)
    if args.rising_only:
        return 0
    print("\nno adhesion (false alarms)")
    print(head)
    for name, make in (
        ("golf", lambda s: real_like.golf_on_marble(seed=s)),
        ("marbles", lambda s: real_like.marbles_on_paper(seed=s)),
        ("steel", steel_null),
    ):
        row(name, make, args.seeds, args.level, a0)
    print("\nadhesion, bounces only (power)")
    print(head)
    for hc3 in (0.001, 0.01, 0.1, 1.0):
        row(f"steel hc={hc3:g}", steel_adhesive(hc3), args.power_seeds, args.level, a0)
    for hc in (1.0, 2.0, 5.0, 10.0):
        row(f"golf hc={hc:g}", golf_adhesive(hc), args.power_seeds, args.level, a0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
