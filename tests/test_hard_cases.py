"""Hard cases of the closed-form model, each named with its expected behaviour.

Issue 2's list: indenter radii from 1 µm to 10 cm, masses across 12 decades,
n from 0.05 to 1.9, ⟨k·w⟩ across 8 decades, drop heights h_c(1 ± 1e−12) and
1e6·h_c must stay finite and accurate; out-of-domain parameters raise errors
that name the parameter.
"""

import itertools
import math

import numpy as np
import pytest

from reboundfit.diagnostics import DomainError
from reboundfit.equations import heights
from reboundfit.params import PAPER

K = PAPER.elastic_constant
RADII = np.geomspace(1e-6, 0.1, 6)
MASSES = np.geomspace(1e-12, 1.0, 7)  # 12 decades
NS = np.array([0.05, 0.3, 0.55, 1.0, 1.5, 1.9])
KWS = np.geomspace(1e-3, 1e5, 5)  # 8 decades


def naive_log_hc(r, m, k, a0, n, kw, g=9.80665, c=3.29):
    """Eq 17 evaluated literally with Python floats (math module), for comparison where it does not overflow."""
    a = ((2 / c) * (225 / 256) ** 0.2) ** n * 2.5 ** ((2 - n) / 5) * r ** ((4 + 3 * n) / 5) * (2 * g) ** (n / 2)
    a *= math.pi * kw
    b = (m * g) ** ((3 + n) / 5) * k ** ((2 - n) / 5) * a0 ** ((8 - n) / 10)
    return math.log((a / b) ** (10 / (6 - 3 * n)))


def test_hard_case_log_critical_height_finite_over_whole_grid():
    grid = np.array(list(itertools.product(RADII, MASSES, NS, KWS)))
    lh = heights.log_critical_height(
        radius=grid[:, 0], mass=grid[:, 1], elastic_constant=K, alpha0=PAPER.alpha0, n=grid[:, 2], kw=grid[:, 3]
    )
    assert lh.shape == (len(grid),)
    assert np.all(np.isfinite(lh))


def test_hard_case_log_critical_height_accurate_where_naive_form_is_representable():
    checked = 0
    for r, m, n, kw in itertools.product(RADII, MASSES, NS, KWS):
        try:
            ref = naive_log_hc(float(r), float(m), K, PAPER.alpha0, float(n), float(kw))
        except (OverflowError, ValueError, ZeroDivisionError):
            continue  # the literal formula overflows: exactly why we work in logs
        got = heights.log_critical_height(mass=m, radius=r, elastic_constant=K, alpha0=PAPER.alpha0, n=n, kw=kw)
        assert got == pytest.approx(ref, rel=1e-11, abs=1e-9)
        checked += 1
    assert checked > 500


def test_hard_case_critical_height_out_of_double_range_raises_naming_h_c():
    # R = 0.1 m, M = 1e-12 kg, n = 1.9, kw = 1e5: ln h_c is huge; h_c itself is not a double.
    lh = heights.log_critical_height(mass=1e-12, radius=0.1, elastic_constant=K, alpha0=PAPER.alpha0, n=1.9, kw=1e5)
    assert lh > 709
    with pytest.raises(DomainError, match="h_c"):
        heights.critical_height(mass=1e-12, radius=0.1, elastic_constant=K, alpha0=PAPER.alpha0, n=1.9, kw=1e5)


@pytest.mark.parametrize("n", NS)
def test_hard_case_drop_just_above_critical_height_is_small_positive_and_accurate(n):
    hc = 0.084
    h = hc * (1 + 1e-12)
    hp = heights.rebound_height(h, hc, PAPER.alpha0, n)
    # h' ≈ α0 h (1 − β) · 1e−12 to first order; the input's own rounding limits agreement to ~1e−4.
    expected = PAPER.alpha0 * h * (1 - (4 + 3 * n) / 10) * math.log(h / hc)
    assert hp > 0
    assert hp == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("n", NS)
def test_hard_case_drop_just_below_critical_height_sticks(n):
    hc = 0.084
    assert heights.rebound_height(hc * (1 - 1e-12), hc, PAPER.alpha0, n) == 0.0
    assert heights.rebound_height(hc, hc, PAPER.alpha0, n) == 0.0


@pytest.mark.parametrize("n", NS)
def test_hard_case_drop_a_million_critical_heights(n):
    hc = 0.084
    h = 1e6 * hc
    hp = heights.rebound_height(h, hc, PAPER.alpha0, n)
    expected = PAPER.alpha0 * h * (1 - 1e6 ** -((6 - 3 * n) / 10))
    assert np.isfinite(hp) and hp == pytest.approx(expected, rel=1e-13)


def test_hard_case_energy_form_finite_for_extreme_balls():
    for r, m in [(1e-6, 1e-12), (0.1, 1.0), (1e-6, 1.0), (0.1, 1e-12)]:
        hp = heights.rebound_height_energy(np.geomspace(1e-9, 1e3, 13), m, r, K, PAPER.alpha0, PAPER.n, PAPER.kw)
        assert np.all(np.isfinite(hp)) and np.all(hp >= 0)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"n": 2.0}, "n"),
        ({"n": 2.5}, "n"),
        ({"n": 0.0}, "n"),
        ({"n": float("nan")}, "n"),
        ({"alpha0": 0.0}, "alpha0"),
        ({"alpha0": 1.01}, "alpha0"),
        ({"alpha0": -0.2}, "alpha0"),
        ({"radius": 0.0}, "radius"),
        ({"radius": -1e-3}, "radius"),
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"kw": 0.0}, "kw"),
        ({"elastic_constant": -1.0}, "elastic_constant"),
    ],
)
def test_hard_case_out_of_domain_names_the_parameter(kwargs, parameter):
    args = {"radius": 2e-3, "mass": 0.262e-3, "elastic_constant": K, "alpha0": 0.625, "n": 0.55, "kw": 35.15}
    args.update(kwargs)
    with pytest.raises(DomainError) as info:
        heights.critical_height(**args)
    assert info.value.parameter == parameter
    assert parameter in str(info.value)


def test_hard_case_parameter_set_refuses_out_of_domain():
    for field, bad in [("n", 2.0), ("alpha0", 1.5), ("poisson", 0.51), ("poisson", -1.0), ("young_modulus", 0.0)]:
        with pytest.raises(DomainError, match=field):
            PAPER.with_(**{field: bad})


def test_hard_case_rebound_refuses_non_positive_heights():
    with pytest.raises(DomainError, match="drop_height"):
        heights.rebound_height(0.0, 0.084, 0.625, 0.55)
    with pytest.raises(DomainError, match="critical_height"):
        heights.rebound_height(0.1, -0.084, 0.625, 0.55)
