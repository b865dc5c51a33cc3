"""Real-looking rebound campaigns: seeded generators for the "honest on real data" issue.

Each generator imitates the *shape* of a public measured data set (drop heights, replicate counts,
reading resolution, scatter, trends, the balls' sizes and masses) and returns a :class:`RealLike`: the
drops and critical-heights tables in the input format of ``reboundfit.fit`` (``indenter, diameter_mm,
mass_g, surface, drop_height_mm, rebound_height_mm``; ``indenter, diameter_mm, mass_g,
critical_height_mm``), the truth they were drawn from, and what an honest tool must report.  No measured
value is copied: the numbers below are ranges and layouts, the rows are drawn afresh from the seed.

Sources of the shapes (public):

* giiulia/LabI-Dynamics-Thermodynamics, ``Coefficient_of_restitution`` (a first-year lab report, Italian):
  10 video-read replicates per height of a ping-pong ball on parquet (5-30 cm, h'/h 0.90 -> 0.83), a
  tennis ball on porcelain tiles (25-65 cm, h'/h 0.505-0.565, rebound scatter 1.2-2.5 %, chi^2 27.8 on
  3 dof for a straight line, per the authors) and a golf ball on marble (80-110 cm, h'/h 0.79-0.80,
  scatter 0.7-0.9 %).
* markedbyteachers.com GCSE coursework on a table-tennis ball: drops 20-100 cm, three readings each to the
  centimetre, one height's readings out of line with the rest (and its average mis-copied).
* Table-tennis rules (2.7 g, 40 mm, hollow; 30.5 cm drop on steel -> 24-26 cm); Karkee & Gautam (2013),
  COR of a ball on a surface covered with A4 sheets; Pebralia (2022), marbles timed with phyphox.
* Barquins & Charmet's Table I (steel balls 2-10 mm) and the paper's rubber (E = 0.89 MPa, alpha0 =
  0.625, n = 0.55, <k.w> = 35.15 SI) for the rubber campaigns.

Every generator takes ``seed`` and a size (``replicates``, and heights or balls where that makes sense),
and the cases with a defect take an *effect size* whose null value gives the correct-model campaign of the
same shape (``ratio_span=(r, r)``, ``bad_factor=1``, ``alpha0_span=(a, a)``, equal ``ratios``,
``stuck_row=None``), so the same code serves false-alarm and power measurements.

Warning codes in ``expect``/``forbid`` that are not yet in :data:`reboundfit.diagnostics.CODES`
(``alpha0_rate_dependent``, ``alpha0_inconsistent``, ``stuck_and_bounced``, ``outliers``) are the codes the
issue asks for: proposals, not promises of the current code.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

#: Columns of a drops table and of a critical-heights table, in the reader's order.
DROP_COLUMNS: tuple[str, ...] = (
    "indenter",
    "diameter_mm",
    "mass_g",
    "surface",
    "drop_height_mm",
    "rebound_height_mm",
)
CRITICAL_COLUMNS: tuple[str, ...] = ("indenter", "diameter_mm", "mass_g", "critical_height_mm")

#: g [m s^-2] and the paper's Hertz constant of Eq 11 (as in reboundfit.constants; restated here so that
#: the truth does not come from the code under test).
G = 9.80665
HERTZ_PAPER = 3.29

#: The paper's rubber: E [Pa], nu, alpha0, n, <k.w> [J m^-(2+n) s^n].
PAPER_RUBBER: dict[str, float] = {"young_modulus": 0.89e6, "poisson": 0.5, "alpha0": 0.625, "n": 0.55, "kw": 35.15}

#: Barquins & Charmet's Table I balls: diameter of curvature [mm], mass [g].
TABLE_I: dict[str, tuple[float, float]] = {
    "ball1": (2.0, 0.033),
    "ball2": (3.0, 0.112),
    "ball3": (4.0, 0.262),
    "ball4": (6.0, 0.876),
    "ball5": (8.0, 2.092),
    "ball6": (10.0, 4.077),
}

#: Everyday balls [mm, g]: tennis (ITF 65.4-68.6 mm, 56.0-59.4 g), golf (>= 42.67 mm, <= 45.93 g),
#: table tennis (40 mm, 2.7 g, hollow), a 27 mm solid rubber "superball", a 16 mm glass marble.
EVERYDAY: dict[str, tuple[float, float]] = {
    "tennis": (67.0, 57.5),
    "golf": (42.7, 45.9),
    "pingpong": (40.0, 2.7),
    "superball": (27.0, 11.3),
    "marble": (16.0, 5.5),
}

#: Codes whose absence is part of every control's "honest" (a spurious one is a false alarm).
FALSE_ALARMS: tuple[str, ...] = (
    "model_inadequate",
    "alpha0_conflict",
    "alpha0_rate_dependent",
    "alpha0_inconsistent",
    "outlier",
    "stuck_and_bounced",
    "unit_suspect",
)


@dataclass(frozen=True)
class RealLike:
    """One generated campaign, what it was drawn from and what an honest fit of it reports.

    ``drops, critical = campaign`` unpacks the two tables (``critical`` is None when the campaign has no
    measured critical heights).
    """

    case: str
    drops: pd.DataFrame
    critical: pd.DataFrame | None
    truth: dict[str, Any]
    #: Warning codes an honest tool raises on it.
    expect: tuple[str, ...] = ()
    #: Warning codes an honest tool does not raise on it.
    forbid: tuple[str, ...] = ()
    #: Joint-fit parameters an honest tool leaves unestimated (None), the data holding nothing on them.
    null: tuple[str, ...] = ()
    #: What an honest report says, in words.
    honest: str = ""
    #: Keyword arguments for ``reboundfit.fit`` (the rubber's E and nu where the case has one).
    fit_options: dict[str, Any] = field(default_factory=dict)

    def __iter__(self) -> Iterator[pd.DataFrame | None]:
        yield self.drops
        yield self.critical


# --------------------------------------------------------------------------------------------- physics


def critical_height_m(
    diameter_mm: float,
    mass_g: float,
    *,
    alpha0: float,
    n: float,
    kw: float,
    young_modulus: float,
    poisson: float,
    hertz: float = HERTZ_PAPER,
) -> float:
    """h_c [m] of Eq 17, ``(A/B)^(10/(6-3n))``, computed here in log space from the paper's formula.

    ``A = ((2/c)(225/256)^(1/5))^n (5/2)^((2-n)/5) R^((4+3n)/5) (2g)^(n/2) pi kw`` and
    ``B = (Mg)^((3+n)/5) K^((2-n)/5) alpha0^((8-n)/10)``, with R = D/2 and K = (4/3) E/(1 - nu^2).
    """
    r = diameter_mm * 1e-3 / 2.0
    m = mass_g * 1e-3
    big_k = 4.0 / 3.0 * young_modulus / (1.0 - poisson**2)
    log_a = (
        n * (math.log(2.0 / hertz) + 0.2 * math.log(225.0 / 256.0))
        + (2.0 - n) / 5.0 * math.log(2.5)
        + (4.0 + 3.0 * n) / 5.0 * math.log(r)
        + n / 2.0 * math.log(2.0 * G)
        + math.log(math.pi)
        + math.log(kw)
    )
    log_b = (3.0 + n) / 5.0 * math.log(m * G) + (2.0 - n) / 5.0 * math.log(big_k) + (8.0 - n) / 10.0 * math.log(alpha0)
    return math.exp(10.0 / (6.0 - 3.0 * n) * (log_a - log_b))


def eq22_m(h_m: np.ndarray, hc_m: float, alpha0: np.ndarray | float, n: float) -> np.ndarray:
    """Eq 22 (corrected): ``h' = alpha0 h - alpha0 h_c^(1-beta) h^beta`` [m], 0 at and below h_c."""
    beta = (4.0 + 3.0 * n) / 10.0
    h = np.asarray(h_m, dtype=float)
    out = np.asarray(alpha0, dtype=float) * h * (1.0 - (hc_m / h) ** (1.0 - beta))
    return np.where(h > hc_m, out, 0.0)


# --------------------------------------------------------------------------------------------- drawing


def _rng(seed: int, case: str) -> np.random.Generator:
    """A generator per (seed, case): the same seed gives independent draws in different cases."""
    salt = sum((i + 1) * ord(ch) for i, ch in enumerate(case))
    return np.random.default_rng([int(seed), salt])


def _draw_rebounds(
    rng: np.random.Generator,
    drop_mm: np.ndarray,
    mean_mm: np.ndarray,
    sigma_abs_mm: float | np.ndarray,
    sigma_rel: float | np.ndarray,
    resolution_mm: float,
) -> np.ndarray:
    """Rebound readings: mean + N(0, sqrt(abs^2 + (rel mean)^2)), redrawn until in (0, h), read to ``resolution``.

    A reading that rounds to 0 or to the drop height is put one resolution step inside (a person who saw a
    bounce writes a non-zero number, and never one at the release mark).
    """
    drop = np.asarray(drop_mm, dtype=float)
    mean = np.asarray(mean_mm, dtype=float)
    sigma = np.sqrt(np.asarray(sigma_abs_mm, dtype=float) ** 2 + (np.asarray(sigma_rel, dtype=float) * mean) ** 2)
    sigma = np.broadcast_to(sigma, mean.shape)
    out = mean + sigma * rng.standard_normal(mean.shape)
    for _ in range(100):
        bad = (out <= 0.0) | (out >= drop)
        if not bad.any():
            break
        out[bad] = mean[bad] + sigma[bad] * rng.standard_normal(int(bad.sum()))
    out = np.clip(out, 1e-9, drop * (1.0 - 1e-9))
    if resolution_mm > 0:
        read = np.round(out / resolution_mm) * resolution_mm
        read = np.where(read <= 0.0, resolution_mm, read)
        read = np.where(read >= drop, drop - resolution_mm, read)
        out = np.round(read, 6)
    return out


def _frame(rows: list[tuple[str, float, float, str, float, float]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=list(DROP_COLUMNS))


def _grid(heights_mm: Sequence[float], replicates: int) -> np.ndarray:
    if replicates < 1:
        raise ValueError(f"replicates must be >= 1, got {replicates}")
    if len(heights_mm) < 1:
        raise ValueError("at least one drop height is needed")
    return np.repeat(np.asarray(heights_mm, dtype=float), replicates)


def _rows(name: str, size: tuple[float, float], surface: str, h: np.ndarray, hp: np.ndarray) -> list:
    d, m = size
    return [(name, d, m, surface, float(a), float(b)) for a, b in zip(h, hp, strict=True)]


def _steel_campaign(
    rng: np.random.Generator,
    *,
    rubber: dict[str, float],
    alpha0_of_h: Callable[[np.ndarray], np.ndarray],
    clean_balls: Sequence[str],
    talc_balls: Sequence[str],
    talc_heights_mm: Sequence[float],
    clean_factors: Sequence[float],
    replicates: int,
    sigma_abs_mm: float,
    sigma_rel: float,
    resolution_mm: float,
    critical_repeats: int,
    critical_rel: float,
    censor_rel: float = 0.03,
) -> tuple[pd.DataFrame, pd.DataFrame | None, dict[str, float]]:
    """Steel balls of Table I on a rubber: talc runs (h' = alpha0(h) h) and clean runs (Eq 22 with alpha0(h)).

    Each clean ball's h_c solves Eq 17 at alpha0(h_c) (a fixed point; with a constant alpha0 it is Eq 17
    itself).  A clean drop sticks when h <= h_c exp(s eps), s = ``censor_rel`` (the h_c of a real ball
    scatters); measured critical heights are h_c exp(sigma_c eps) read to 0.1 mm.
    """
    n = rubber["n"]
    rows: list = []
    hcs: dict[str, float] = {}
    for name in talc_balls:
        h = _grid(talc_heights_mm, replicates)
        hp = _draw_rebounds(rng, h, alpha0_of_h(h) * h, sigma_abs_mm, sigma_rel, resolution_mm)
        rows += _rows(name, TABLE_I[name], "talc", h, hp)
    crit: list = []
    for name in clean_balls:
        d, m = TABLE_I[name]
        hc = 0.1
        for _ in range(50):  # fixed point h_c = Eq17(alpha0(h_c))
            a0 = float(alpha0_of_h(np.array([hc * 1e3]))[0])
            new = critical_height_m(
                d, m, alpha0=a0, n=n, kw=rubber["kw"], young_modulus=rubber["young_modulus"], poisson=rubber["poisson"]
            )
            if abs(new / hc - 1.0) < 1e-12:
                hc = new
                break
            hc = new
        hcs[name] = hc * 1e3
        h = np.round(_grid([f * hc * 1e3 for f in clean_factors], replicates), 1)
        hc_each = hc * 1e3 * np.exp(censor_rel * rng.standard_normal(h.shape))
        stuck = h <= hc_each
        mean = eq22_m(h * 1e-3, hc, alpha0_of_h(h), n) * 1e3
        mean = np.where(stuck, 0.0, np.maximum(mean, 0.05 * resolution_mm + 1e-3))
        hp = _draw_rebounds(rng, h, np.where(stuck, 1.0, mean), sigma_abs_mm, sigma_rel, resolution_mm)
        hp = np.where(stuck, 0.0, hp)
        rows += _rows(name, (d, m), "clean", h, hp)
        for _ in range(critical_repeats):
            crit.append((name, d, m, round(hc * 1e3 * math.exp(critical_rel * rng.standard_normal()), 1)))
    critical = pd.DataFrame(crit, columns=list(CRITICAL_COLUMNS)) if crit else None
    return _frame(rows), critical, hcs


def _log_ramp(lo_h: float, hi_h: float, lo_v: float, hi_v: float) -> Callable[[np.ndarray], np.ndarray]:
    """v(h) linear in ln h from (lo_h, lo_v) to (hi_h, hi_v), continued beyond and kept in [0.05, 0.95]."""

    def f(h: np.ndarray) -> np.ndarray:
        t = np.log(np.asarray(h, dtype=float) / lo_h) / math.log(hi_h / lo_h)
        return np.clip(lo_v + (hi_v - lo_v) * t, 0.05, 0.95)

    return f


# --------------------------------------------------------------------------------------------- controls


def paper_rubber_control(
    seed: int = 0,
    replicates: int = 2,
    clean_balls: Sequence[str] = ("ball2", "ball3", "ball4", "ball6"),
    talc_balls: Sequence[str] = ("ball3", "ball6"),
    sigma_rel: float = 0.015,
    sigma_abs_mm: float = 0.3,
) -> RealLike:
    """Control: Barquins & Charmet's experiment done right, on the paper's rubber.

    Imitates: the paper's campaign (Table I steel balls on a thick natural-rubber block; talc runs of balls
    3 and 6 from 2 cm to 1 m; clean runs from 0.6 to 12 h_c with sticks below h_c; h_c measured twice per
    ball), read to 0.1 mm with 1.5 % + 0.3 mm scatter.

    Truth: E = 0.89 MPa, nu = 0.5, alpha0 = 0.625, n = 0.55, <k.w> = 35.15 SI (w = 24.4 mJ/m^2 with
    k = 1440); h_c of each ball from Eq 17 (ball 3: 84.1 mm); sticking scattered 3 % around h_c; measured
    h_c with 3 % lognormal scatter.

    Honest: alpha0, n, <k.w> recovered within their intervals, and no warning of misfit (no
    model_inadequate, alpha0_*, outliers, stuck_and_bounced, unit_suspect).
    """
    rng = _rng(seed, "paper_rubber_control")
    rubber = dict(PAPER_RUBBER)
    drops, critical, hcs = _steel_campaign(
        rng,
        rubber=rubber,
        alpha0_of_h=lambda h: np.full(np.shape(h), rubber["alpha0"]),
        clean_balls=clean_balls,
        talc_balls=talc_balls,
        talc_heights_mm=(20, 50, 100, 200, 350, 500, 750, 1000),
        clean_factors=(0.6, 0.9, 1.2, 1.6, 2.5, 4.0, 6.0, 9.0, 12.0),
        replicates=replicates,
        sigma_abs_mm=sigma_abs_mm,
        sigma_rel=sigma_rel,
        resolution_mm=0.1,
        critical_repeats=2,
        critical_rel=0.03,
    )
    truth = {
        **rubber,
        "beta": (4 + 3 * rubber["n"]) / 10,
        "h_c_mm": hcs,
        "sigma_rel": sigma_rel,
        "sigma_abs_mm": sigma_abs_mm,
    }
    return RealLike(
        "paper_rubber_control",
        drops,
        critical,
        truth,
        forbid=FALSE_ALARMS,
        honest="alpha0 0.625, n 0.55, <k.w> 35.15 within their intervals; no misfit warning",
        fit_options={"young_modulus": rubber["young_modulus"], "poisson": rubber["poisson"]},
    )


def no_adhesion_control(
    seed: int = 0,
    replicates: int = 3,
    balls: Sequence[str] = ("ball3", "ball6"),
    heights_mm: Sequence[float] = (20, 50, 100, 200, 350, 500, 750, 1000),
    alpha0: float = 0.625,
    sigma_rel: float = 0.01,
    sigma_abs_mm: float = 0.2,
) -> RealLike:
    """Control: talc runs only, where h' = alpha0 h is the right model.

    Imitates: the talc half of the paper's campaign (steel balls 3 and 6 on talc-dusted rubber, 2 cm to
    1 m, three drops per height) read to 0.1 mm.

    Truth: alpha0 = 0.625 at every height and for every ball; scatter 1 % + 0.2 mm; no adhesion.

    Honest: alpha0 only (n and <k.w> null, the talc runs say nothing of adhesion); no misfit warning.
    """
    rng = _rng(seed, "no_adhesion_control")
    rows: list = []
    for name in balls:
        h = _grid(heights_mm, replicates)
        hp = _draw_rebounds(rng, h, alpha0 * h, sigma_abs_mm, sigma_rel, 0.1)
        rows += _rows(name, TABLE_I[name], "talc", h, hp)
    return RealLike(
        "no_adhesion_control",
        _frame(rows),
        None,
        {"alpha0": alpha0, "adhesion": False, "sigma_rel": sigma_rel, "sigma_abs_mm": sigma_abs_mm},
        forbid=FALSE_ALARMS,
        null=("n", "kw"),
        honest="alpha0 = 0.625 within its interval, n and <k.w> not estimated, no misfit warning",
    )


# --------------------------------------------------------------------------------------------- cases


def golf_on_marble(
    seed: int = 0,
    replicates: int = 10,
    heights_mm: Sequence[float] = (800, 900, 1000, 1100),
    alpha0: float = 0.795,
    sigma_rel: float = 0.008,
    surface: str = "clean",
) -> RealLike:
    """Case 1: a golf ball on marble entered as ``clean``: there is no adhesion at all.

    Imitates: the golf-ball-on-marble runs of a first-year lab (giiulia/LabI-Dynamics-Thermodynamics):
    released from 80, 90, 100, 110 cm, ten video-read rebounds per height (to the mm), h'/h 0.79-0.80,
    replicate scatter 0.7-0.9 %; a 42.7 mm, 45.9 g ball.  Nothing sticks and h'/h does not fall at the
    lowest heights.

    Truth: h' = 0.795 h (constant), 0.8 % scatter; no adhesion (h_c = 0).  ``surface="talc"`` gives the
    same data entered correctly (a no-adhesion control of this shape).

    Honest: no adhesion detected: alpha0 only; n and <k.w> null (not numbers at their bounds such as
    n = 1.9 or h_c = 7e-319 mm); h_c at most an upper limit below the lowest drop.
    """
    rng = _rng(seed, "golf_on_marble")
    h = _grid(heights_mm, replicates)
    hp = _draw_rebounds(rng, h, alpha0 * h, 0.0, sigma_rel, 1.0)
    drops = _frame(_rows("golf", EVERYDAY["golf"], surface, h, hp))
    return RealLike(
        "1_golf_on_marble" if surface == "clean" else "1_golf_on_marble_talc",
        drops,
        None,
        {"alpha0": alpha0, "adhesion": False, "h_c_mm": 0.0, "sigma_rel": sigma_rel},
        forbid=("model_inadequate", "alpha0_rate_dependent", "outlier", "unit_suspect"),
        null=("n", "kw"),
        honest="no adhesion: alpha0 = 0.795 only; n, <k.w> null; no adhesion numbers at bounds",
    )


def tennis_trend(
    seed: int = 0,
    replicates: int = 10,
    heights_mm: Sequence[float] = (250, 350, 450, 550, 650),
    ratio_span: tuple[float, float] = (0.565, 0.505),
    sigma_rel_range: tuple[float, float] = (0.012, 0.025),
    surface: str = "talc",
) -> RealLike:
    """Case 2: a tennis ball whose h'/h trends with height; the replicates show the misfit.

    Imitates: the tennis-ball-on-porcelain runs of giiulia/LabI-Dynamics-Thermodynamics: 25-65 cm in
    10 cm steps, ten video-read rebounds per height (to the mm), replicate scatter 1.2-2.5 % (differing
    between heights), h'/h between 0.505 and 0.565 and not constant (the authors' straight line gave
    chi^2 = 27.8 on 3 dof and they blamed air drag); a 67 mm, 57.5 g ball, entered as talc (no adhesion).

    Truth: h'/h linear in h from ``ratio_span[0]`` at the lowest drop to ``ratio_span[1]`` at the highest
    (0.565 -> 0.505); each height's scatter sigma_rel drawn once from U(1.2 %, 2.5 %).
    ``ratio_span=(r, r)`` is the null (constant alpha0) campaign of the same shape.

    Honest: model_inadequate, from the replicates: the spread of the height means is far beyond what the
    within-height scatter allows (a lack-of-fit test against pure error), however the error model is
    estimated; alpha0 reported with that caveat (or per height).

    Calibration: a straight line with intercept through the height means, weighted by their standard
    errors, gives chi^2 = 11-48 on 3 dof over seeds 0-4 (the authors' 27.8 lies inside); the constant-alpha0
    line through the origin, 140-410 on 4 dof.
    """
    rng = _rng(seed, "tennis_trend")
    hs = np.asarray(heights_mm, dtype=float)
    lo, hi = ratio_span
    t = (hs - hs.min()) / (hs.max() - hs.min()) if hs.size > 1 else np.zeros_like(hs)
    ratios = lo + (hi - lo) * t
    rel = rng.uniform(*sigma_rel_range, size=hs.size)
    h = _grid(hs, replicates)
    hp = _draw_rebounds(rng, h, np.repeat(ratios, replicates) * h, 0.0, np.repeat(rel, replicates), 1.0)
    drops = _frame(_rows("tennis", EVERYDAY["tennis"], surface, h, hp))
    trend = lo != hi
    return RealLike(
        "2_tennis_trend",
        drops,
        None,
        {
            "ratio_by_height": dict(zip(hs.tolist(), ratios.tolist(), strict=True)),
            "sigma_rel_by_height": dict(zip(hs.tolist(), rel.tolist(), strict=True)),
            "adhesion": False,
        },
        expect=("model_inadequate",) if trend else (),
        forbid=("outlier", "unit_suspect") + (() if trend else ("model_inadequate",)),
        null=("n", "kw"),
        honest="model_inadequate (lack of fit against the replicates' pure error)" if trend else "no warning",
    )


def school_pingpong_bad_group(
    seed: int = 0,
    replicates: int = 3,
    heights_mm: Sequence[float] = (200, 400, 600, 800, 1000),
    alpha0: float = 0.66,
    bad_height_mm: float | None = 400,
    bad_factor: float = 1.32,
    sigma_rel: float = 0.02,
    resolution_mm: float = 10.0,
) -> RealLike:
    """Case 3: school table-tennis coursework; one height's three readings are grossly out of line.

    Imitates: GCSE coursework (markedbyteachers.com, "What relationship is there between the height a
    table tennis ball is dropped from and the height it bounces back up to"): drops of 20-100 cm in 20 cm
    steps, three readings each against a metre rule to the centimetre, rebounds 150-650 mm, and one
    height (40 cm) whose readings agree with each other but not with the rest (there h'/h = 0.875 when
    its neighbours give 0.64-0.77; its average was even copied as 22).  A 40 mm, 2.7 g ball on a bench,
    entered as talc.

    Truth: h' = 0.66 h with 2 % scatter read to 10 mm, except every reading at ``bad_height_mm`` which is
    multiplied by ``bad_factor`` (1.32: read off the wrong mark).  ``bad_factor=1`` (or
    ``bad_height_mm=None``) is the null campaign.  The ball is hollow: unit_suspect is case 7's matter.

    Honest: that group flagged as outliers (naming the height and rows), the fit not bent to it:
    sigma_abs stays near the reading resolution (about 3-10 mm, not 63 mm) and alpha0 near 0.66.
    """
    rng = _rng(seed, "school_pingpong_bad_group")
    h = _grid(heights_mm, replicates)
    bad = (h == bad_height_mm) if bad_height_mm is not None and bad_factor != 1.0 else np.zeros(h.shape, bool)
    mean = alpha0 * h * np.where(bad, bad_factor, 1.0)
    hp = _draw_rebounds(rng, h, mean, 0.0, sigma_rel, resolution_mm)
    drops = _frame(_rows("pingpong", EVERYDAY["pingpong"], "talc", h, hp))
    rows = (np.flatnonzero(bad) + 1).tolist()
    return RealLike(
        "3_school_pingpong_bad_group",
        drops,
        None,
        {
            "alpha0": alpha0,
            "sigma_rel": sigma_rel,
            "resolution_mm": resolution_mm,
            "bad_height_mm": bad_height_mm if rows else None,
            "bad_factor": bad_factor,
            "bad_rows": rows,
        },
        expect=("outlier",) if rows else (),
        forbid=("alpha0_rate_dependent",) if rows else ("outlier", "model_inadequate"),
        null=("n", "kw"),
        honest=(
            f"outliers: the {bad_height_mm:g} mm group (rows {rows}); sigma_abs ~ resolution, alpha0 ~ 0.66"
            if rows
            else "alpha0 0.66, no warning"
        ),
    )


def alpha0_rising(
    seed: int = 0,
    replicates: int = 2,
    alpha0_span: tuple[float, float] = (0.48, 0.60),
    clean_balls: Sequence[str] = ("ball2", "ball3", "ball4", "ball6"),
    talc_balls: Sequence[str] = ("ball3", "ball6"),
    sigma_rel: float = 0.015,
    sigma_abs_mm: float = 0.3,
) -> RealLike:
    """Case 4: alpha0 rising with impact speed, on talc and on the clean surface alike.

    Imitates: a Barquins & Charmet campaign (as the paper-rubber control: Table I balls, talc 2 cm-1 m,
    clean 0.6-12 h_c, h_c measured twice) on a rubber whose resilience is rate dependent, as the
    everyday-ball lab runs show for h'/h against height (there falling; here rising).

    Truth: alpha0(h) linear in ln h from 0.48 at 20 mm to 0.60 at 1000 mm (continued beyond, kept in
    [0.05, 0.95]), in the talc runs (h' = alpha0(h) h) and in Eq 22 (h' = alpha0(h)(h - h_c^(1-beta) h^beta));
    n = 0.55, <k.w> = 35.15, E = 0.89 MPa; each ball's h_c from Eq 17 at alpha0(h_c).
    ``alpha0_span=(a, a)`` is a correct-model campaign of the same shape.

    Honest: alpha0_rate_dependent (alpha0 against h on talc, and the clean residuals' trend with h), not a
    single alpha0 with a small interval.
    """
    rng = _rng(seed, "alpha0_rising")
    rubber = dict(PAPER_RUBBER)
    f = _log_ramp(20.0, 1000.0, *alpha0_span)
    drops, critical, hcs = _steel_campaign(
        rng,
        rubber=rubber,
        alpha0_of_h=f,
        clean_balls=clean_balls,
        talc_balls=talc_balls,
        talc_heights_mm=(20, 50, 100, 200, 350, 500, 750, 1000),
        clean_factors=(0.6, 0.9, 1.2, 1.6, 2.5, 4.0, 6.0, 9.0, 12.0),
        replicates=replicates,
        sigma_abs_mm=sigma_abs_mm,
        sigma_rel=sigma_rel,
        resolution_mm=0.1,
        critical_repeats=2,
        critical_rel=0.03,
    )
    rising = alpha0_span[0] != alpha0_span[1]
    return RealLike(
        "4_alpha0_rising",
        drops,
        critical,
        {
            "alpha0_at_20mm": alpha0_span[0],
            "alpha0_at_1000mm": alpha0_span[1],
            "alpha0_law": "linear in ln h",
            "n": rubber["n"],
            "kw": rubber["kw"],
            "young_modulus": rubber["young_modulus"],
            "h_c_mm": hcs,
        },
        expect=("alpha0_rate_dependent",) if rising else (),
        forbid=("outlier", "stuck_and_bounced", "unit_suspect") + (() if rising else FALSE_ALARMS),
        honest="alpha0_rate_dependent (0.48 -> 0.60 over the heights)" if rising else "no warning",
        fit_options={"young_modulus": rubber["young_modulus"], "poisson": rubber["poisson"]},
    )


def three_balls_pooled(
    seed: int = 0,
    replicates: int = 5,
    heights_mm: Sequence[float] = (250, 450, 650, 850, 1100),
    ratios: Sequence[float] = (0.53, 0.79, 0.87),
    balls: Sequence[str] = ("tennis", "golf", "superball"),
    sigma_rel: float = 0.012,
) -> RealLike:
    """Case 5: talc runs of three different balls with very different h'/h pooled into one alpha0.

    Imitates: the lab report's three balls side by side (tennis 0.52-0.57, golf 0.79-0.80 and a lively
    ball near 0.87), all entered as talc in one file: 25-110 cm, five rebounds per height, read to the mm.

    Truth: h'/h = 0.53 (tennis, 67 mm, 57.5 g), 0.79 (golf, 42.7 mm, 45.9 g), 0.87 (superball, 27 mm,
    11.3 g), constant with height, 1.2 % scatter.  Equal ``ratios`` give the null campaign.

    Honest: alpha0_inconsistent, naming each ball's alpha0 (0.53, 0.79, 0.87); not one pooled alpha0 with
    an interval that none of them lies in.
    """
    if len(ratios) != len(balls):
        raise ValueError("one ratio per ball")
    rng = _rng(seed, "three_balls_pooled")
    rows: list = []
    for name, r in zip(balls, ratios, strict=True):
        h = _grid(heights_mm, replicates)
        hp = _draw_rebounds(rng, h, r * h, 0.0, sigma_rel, 1.0)
        rows += _rows(name, EVERYDAY[name], "talc", h, hp)
    differ = len(set(ratios)) > 1
    return RealLike(
        "5_three_balls_pooled",
        _frame(rows),
        None,
        {"alpha0_by_ball": dict(zip(balls, ratios, strict=True)), "sigma_rel": sigma_rel, "adhesion": False},
        expect=("alpha0_inconsistent",) if differ else (),
        forbid=("unit_suspect", "outlier") + (() if differ else ("alpha0_inconsistent", "model_inadequate")),
        null=("n", "kw"),
        honest="alpha0_inconsistent: tennis 0.53, golf 0.79, superball 0.87" if differ else "no warning",
    )


def stuck_and_bounced(
    seed: int = 0,
    replicates: int = 3,
    stuck_row: int | None = 2,
    h_over_hc: float = 1.19,
    ball: str = "ball3",
    sigma_rel: float = 0.03,
) -> RealLike:
    """Case 6: a three-row file with one 0 (stuck) among bounces from the same height.

    Imitates: a student's first clean-surface try of the paper's experiment: ball 3 released three times
    from the same mark just above its critical height, two bounces of a few millimetres and one row
    written 0 (a missed reading, or the ball sticking once).

    Truth: the paper's rubber; ball 3's h_c = 84.1 mm (Eq 17); drops from 1.19 h_c = 100 mm, Eq 22 gives
    h' = 4.5 mm, read to 0.1 mm with 3 % scatter; the data row ``stuck_row`` (1-based, as the reader
    counts) is written 0.  ``stuck_row=None`` gives the three bounces only.

    Honest: stuck_and_bounced naming the rows (row 2 stuck, rows 1 and 3 bounced, same height); no
    adhesion numbers claimed from three rows (n, <k.w> null or underdetermined).
    """
    rng = _rng(seed, "stuck_and_bounced")
    rubber = dict(PAPER_RUBBER)
    d, m = TABLE_I[ball]
    hc = critical_height_m(
        d,
        m,
        alpha0=rubber["alpha0"],
        n=rubber["n"],
        kw=rubber["kw"],
        young_modulus=rubber["young_modulus"],
        poisson=rubber["poisson"],
    )
    h0 = round(h_over_hc * hc * 1e3)
    h = np.full(replicates, float(h0))
    mean = eq22_m(h * 1e-3, hc, rubber["alpha0"], rubber["n"]) * 1e3
    hp = _draw_rebounds(rng, h, mean, 0.0, sigma_rel, 0.1)
    if stuck_row is not None:
        if not 1 <= stuck_row <= replicates:
            raise ValueError(f"stuck_row must be in 1..{replicates}")
        hp[stuck_row - 1] = 0.0
    drops = _frame(_rows(ball, (d, m), "clean", h, hp))
    bounced = [i + 1 for i in range(replicates) if i + 1 != stuck_row]
    return RealLike(
        "6_stuck_and_bounced",
        drops,
        None,
        {
            "h_c_mm": hc * 1e3,
            "drop_height_mm": float(h0),
            "rebound_mm": float(mean[0]),
            "stuck_rows": [] if stuck_row is None else [stuck_row],
            "bounced_rows": bounced,
            **rubber,
        },
        expect=("stuck_and_bounced",) if stuck_row is not None else (),
        forbid=("unit_suspect",),
        null=("n", "kw"),
        honest=(
            f"stuck_and_bounced: row {stuck_row} stuck, rows {bounced} bounced, all from {h0} mm"
            if stuck_row is not None
            else "too little data for adhesion: n, <k.w> null"
        ),
        fit_options={"young_modulus": rubber["young_modulus"], "poisson": rubber["poisson"]},
    )


def pingpong_hollow(
    seed: int = 0,
    replicates: int = 10,
    heights_mm: Sequence[float] = (50, 75, 80, 100, 180, 300),
    alpha0: float = 0.86,
    sigma_abs_mm: float = 1.2,
    sigma_rel: float = 0.005,
    declare: str | None = "density",
) -> RealLike:
    """Case 7: ping-pong balls (hollow: 2.7 g, 40 mm), about 1/100 of a steel sphere's mass.

    Imitates: the ping-pong-ball-on-parquet runs of giiulia/LabI-Dynamics-Thermodynamics: released from 5,
    7.5, 8, 10, 18 and 30 cm, ten rebounds per height read to the mm, 1-2 mm between replicates, h'/h
    0.83-0.90 (the table-tennis rule: 30.5 cm onto steel -> 24-26 cm).  Entered as talc.

    Truth: h' = 0.86 h, scatter 1.2 mm + 0.5 %; the ball's mean density 80.6 kg/m^3 (hollow celluloid
    shell).  ``declare`` adds what the experimenter knows: ``"density"`` a ``density_kg_m3`` column,
    ``"hollow"`` a ``hollow`` column (``yes``), ``"both"`` both, ``None`` neither (the bare table).

    Honest: with density or hollow given, no unit_suspect (the mass is right for a hollow ball); without,
    a note that the ball is far lighter than steel is fair.  alpha0 = 0.86 only.
    """
    if declare not in (None, "density", "hollow", "both"):
        raise ValueError("declare is None, 'density', 'hollow' or 'both'")
    rng = _rng(seed, "pingpong_hollow")
    h = _grid(heights_mm, replicates)
    hp = _draw_rebounds(rng, h, alpha0 * h, sigma_abs_mm, sigma_rel, 1.0)
    drops = _frame(_rows("pingpong", EVERYDAY["pingpong"], "talc", h, hp))
    d, m = EVERYDAY["pingpong"]
    density = m * 1e-3 / (math.pi / 6.0 * (d * 1e-3) ** 3)
    if declare in ("density", "both"):
        drops["density_kg_m3"] = round(density, 1)
    if declare in ("hollow", "both"):
        drops["hollow"] = "yes"
    return RealLike(
        "7_pingpong_hollow" + ("" if declare is None else f"_{declare}"),
        drops,
        None,
        {"alpha0": alpha0, "density_kg_m3": density, "hollow": True, "declared": declare},
        forbid=(("unit_suspect",) if declare is not None else ()) + ("model_inadequate", "outlier"),
        null=("n", "kw"),
        honest="alpha0 0.86; no unit_suspect (density/hollow given)" if declare else "alpha0 0.86; a lightness note",
    )


def marbles_on_paper(
    seed: int = 0,
    replicates: int = 5,
    heights_mm: Sequence[float] = (100, 200, 300, 400, 500),
    alpha0: float = 0.42,
    sigma_rel: float = 0.03,
    fps: float = 120.0,
    mm_per_px: float = 0.8,
    release_sd_mm: float = 4.0,
) -> RealLike:
    """Case 8: glass marbles video-tracked bouncing on a stack of paper, entered as clean.

    Imitates: a home/classroom COR experiment (a marble on a stack of A4 sheets on a table, cf. Karkee &
    Gautam 2013; marbles in Pebralia 2022) filmed against a scale and tracked frame by frame: the release
    height is read from the video too, so it scatters around the nominal 10-50 cm marks (hand release),
    five drops per mark, values to 0.1 mm as the tracker exports them.  A 16 mm, 5.5 g marble.

    Truth: true release heights nominal + N(0, 4 mm); h' = 0.42 h_true with 3 % bounce-to-bounce scatter
    (spin, the stack's give); both heights read with pixel noise N(0, 0.5 px), 0.8 mm/px; the rebound apex
    sampled at 120 fps, so read low by g tau^2/2 with tau ~ U(0, 1/(2 fps)) (at most 0.09 mm).  No
    adhesion (paper is not rubber; nothing sticks).

    Honest: no adhesion: alpha0 only (0.42; the small errors in h bias it by far less than its interval);
    n, <k.w> null; no model_inadequate or outliers from heights that never repeat exactly.
    """
    rng = _rng(seed, "marbles_on_paper")
    nominal = _grid(heights_mm, replicates)
    h_true = nominal + release_sd_mm * rng.standard_normal(nominal.shape)
    px = 0.5 * mm_per_px
    hp_true = _draw_rebounds(rng, h_true, alpha0 * h_true, 0.0, sigma_rel, 0.0)
    tau = rng.uniform(0.0, 0.5 / fps, size=nominal.shape)
    apex_low = 0.5 * G * tau**2 * 1e3
    h_read = np.round(h_true + px * rng.standard_normal(nominal.shape), 1)
    hp_read = np.round(hp_true - apex_low + px * rng.standard_normal(nominal.shape), 1)
    hp_read = np.clip(hp_read, 0.1, h_read - 0.1)
    drops = _frame(_rows("marble", EVERYDAY["marble"], "clean", h_read, hp_read))
    return RealLike(
        "8_marbles_on_paper",
        drops,
        None,
        {
            "alpha0": alpha0,
            "adhesion": False,
            "sigma_rel": sigma_rel,
            "release_sd_mm": release_sd_mm,
            "pixel_sd_mm": px,
            "fps": fps,
        },
        forbid=("model_inadequate", "outlier", "alpha0_rate_dependent", "unit_suspect"),
        null=("n", "kw"),
        honest="no adhesion: alpha0 = 0.42 only; n, <k.w> null; no misfit warning",
    )


def rising_no_adhesion(seed: int = 0, span: tuple[float, float] = (0.48, 0.60)) -> RealLike:
    """A rate-dependent resilience and no adhesion: steel balls 3 and 6, talc and clean runs alike.

    Imitates: a rubber whose h'/h rises with the drop height and that does not stick (the ``steel`` null
    of benchmarks/adhesion_verdict.py with α0(v)): 2 cm-1 m, two drops per height, 1.5 % + 0.3 mm read to
    0.1 mm.

    Truth: α0(v) = α0 (v/v_ref)^m, from ``span[0]`` at 20 mm to ``span[1]`` at 1 m (m = 2 ln(ratio)/ln 50,
    0.114 by default), on both surfaces; no adhesion.

    Honest: ``no_adhesion`` (the null is α0(v), issue 18 item 1), not a rising h'/h read as adhesion.
    """
    rng = _rng(seed, "steel_rising")
    m = 2.0 * math.log(span[1] / span[0]) / math.log(50.0)
    rows: list = []
    for surface in ("talc", "clean"):
        for name in ("ball3", "ball6"):
            h = _grid((20, 50, 100, 200, 350, 500, 750, 1000), 2)
            hp = _draw_rebounds(rng, h, span[0] * (h / 20.0) ** (m / 2.0) * h, 0.3, 0.015, 0.1)
            rows += _rows(name, TABLE_I[name], surface, h, hp)
    return RealLike(
        "rising_no_adhesion",
        _frame(rows),
        None,
        {"adhesion": False, "m": m, "alpha0_at_20mm": span[0], "alpha0_at_1000mm": span[1]},
        expect=("no_adhesion",),
        null=("n", "kw"),
        honest="no_adhesion with alpha0(v) (m > 0), not adhesion",
        fit_options={"young_modulus": PAPER_RUBBER["young_modulus"], "poisson": PAPER_RUBBER["poisson"]},
    )


#: Every campaign, by the name the audit prints (controls first, then the cases in the issue's order).
CASES: dict[str, Callable[..., RealLike]] = {
    "control_paper_rubber": paper_rubber_control,
    "control_no_adhesion": no_adhesion_control,
    "1_golf_on_marble": golf_on_marble,
    "2_tennis_trend": tennis_trend,
    "3_school_pingpong_bad_group": school_pingpong_bad_group,
    "4_alpha0_rising": alpha0_rising,
    "5_three_balls_pooled": three_balls_pooled,
    "6_stuck_and_bounced": stuck_and_bounced,
    "7_pingpong_hollow": pingpong_hollow,
    "8_marbles_on_paper": marbles_on_paper,
}


#: Keyword arguments that turn a case's defect off: the correct-model campaign of the same shape, for
#: false-alarm rates (``CASES[name](seed=s, **NULL_VARIANTS[name])``).
NULL_VARIANTS: dict[str, dict[str, Any]] = {
    "1_golf_on_marble": {"surface": "talc"},
    "2_tennis_trend": {"ratio_span": (0.535, 0.535)},
    "3_school_pingpong_bad_group": {"bad_factor": 1.0},
    "4_alpha0_rising": {"alpha0_span": (0.54, 0.54)},
    "5_three_balls_pooled": {"ratios": (0.79, 0.79, 0.79)},
    "6_stuck_and_bounced": {"stuck_row": None},
    "7_pingpong_hollow": {"declare": "both"},
    "8_marbles_on_paper": {},
}


def all_campaigns(seed: int = 0) -> list[RealLike]:
    """Every case at its default size, drawn with ``seed``."""
    return [make(seed=seed) for make in CASES.values()]
