"""The peers' criteria (Thornton & Ning 1998) and the viscoelastic restitution (Brilliantov et al. 1996).

Hand values, the JKR integral behind Thornton & Ning's constants, limits and scalings of the
sticking velocity; the Padé e(v) of Müller & Pöschel (2011) against the integrated equation of
motion; domain errors that name the parameter.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq, minimize_scalar

from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import DomainError
from reboundfit.equations import contact, peers
from reboundfit.equations import viscoelastic as ve
from reboundfit.params import PAPER
from reboundfit.units import HERTZ_HALF_TIME_FACTOR, STANDARD_GRAVITY

BALL3 = CATALOG["ball3"]
E_STAR = 0.89e6 / (1.0 - 0.5**2)  # the paper's E = 0.89 MPa, ν = 0.5, rigid steel: E* = E/(1 − ν²)
W_PAPER = 35.15 / 1440.0  # w = ⟨k·w⟩/k [J m^-2]


# ---------------------------------------------------------------- Thornton & Ning: hand values


def test_sticking_velocity_of_ball3_by_hand():
    r, m = 2e-3, 0.262e-3  # Table I ball 3: D = 4 mm, M = 0.262 g
    rho = m / (4.0 / 3.0 * math.pi * r**3)  # 7818 kg m^-3, steel
    vs = 1.84 * (W_PAPER**5 / (rho**3 * E_STAR**2 * r**5)) ** (1.0 / 6.0)
    assert rho == pytest.approx(7818.5, rel=1e-4)
    assert vs == pytest.approx(1.581e-3, rel=1e-3)  # worked by hand: 1.84 × (4.02e-19)^(1/6)
    got = peers.thornton_ning_sticking_velocity(W_PAPER, BALL3.radius, BALL3.mass, E_STAR)
    assert got == pytest.approx(vs, rel=1e-12)
    h = peers.thornton_ning_critical_height(W_PAPER, BALL3.radius, BALL3.mass, E_STAR)
    assert h == pytest.approx(vs**2 / (2.0 * STANDARD_GRAVITY), rel=1e-12)
    assert h == pytest.approx(1.274e-7, rel=1e-3)  # 0.13 µm


def test_sticking_velocity_in_unit_numbers():
    # w = E* = R = ρ = 1 (M = 4π/3) leaves the bare prefactor; w = 64 multiplies it by 64^(5/6) = 32
    m = 4.0 / 3.0 * math.pi
    assert peers.thornton_ning_sticking_velocity(1.0, 1.0, m, 1.0) == pytest.approx(1.84, rel=1e-14)
    assert peers.thornton_ning_sticking_velocity(64.0, 1.0, m, 1.0) == pytest.approx(1.84 * 32.0, rel=1e-13)
    assert peers.thornton_ning_separation_energy(8.0, 1.0, 1.0) == pytest.approx(7.09 * 32.0, rel=1e-14)


def test_reduced_modulus_and_effective_density():
    assert peers.reduced_modulus(0.89e6, 0.5) == pytest.approx(1.186667e6, rel=1e-6)
    # E* = 3K/4 with the paper's K = (4/3)E/(1 − ν²)
    assert peers.reduced_modulus(PAPER.young_modulus, PAPER.poisson) == pytest.approx(0.75 * PAPER.elastic_constant)
    # projectile 4: 0.262 g on a 6 mm tip, far lighter than a steel sphere of that radius
    p4 = CATALOG["projectile4"]
    assert peers.effective_density(p4.radius, p4.mass) == pytest.approx(0.262e-3 / (4 / 3 * math.pi * 3e-3**3))
    assert peers.effective_density(p4.radius, p4.mass) < 0.3 * peers.effective_density(BALL3.radius, BALL3.mass)


def test_no_adhesion_no_threshold():
    vs = peers.thornton_ning_sticking_velocity([0.0, W_PAPER], BALL3.radius, BALL3.mass, E_STAR)
    assert vs[0] == 0.0 and vs[1] > 0.0
    assert peers.thornton_ning_critical_height(0.0, BALL3.radius, BALL3.mass, E_STAR) == 0.0
    assert peers.thornton_ning_restitution(1.0, 0.0) == 1.0


# ------------------------------------------- Thornton & Ning's 7.09 and 1.84 from the JKR curve, Γ = w


def test_jkr_separation_work_gives_the_prefactors_with_gamma_equal_w():
    """Integrate the JKR curve of :mod:`contact` (pull-off 1.5πwR) from snap-in to fixed-grip snap-off."""
    r, k, w = BALL3.radius, PAPER.elastic_constant, W_PAPER
    e_star = 0.75 * k

    def delta(a):  # the JKR branch: G(a, δ) = w with δ < a²/R (Eq 5 at fixed penetration)
        return a**2 / r - math.sqrt(8.0 * math.pi * a * w / (3.0 * k))

    def load(a):
        return contact.load_from_penetration(a, delta(a), r, k)

    a_scale = (w * r**2 / k) ** (1.0 / 3.0)
    assert contact.energy_release_rate_at_penetration(a_scale, delta(a_scale), r, k) == pytest.approx(w)
    a_in = brentq(delta, 0.5 * a_scale, 10 * a_scale, xtol=1e-16, rtol=1e-14)  # snap-in: δ = 0
    a_off = minimize_scalar(delta, bounds=(1e-3 * a_scale, a_in), method="bounded", options={"xatol": 1e-14}).x
    # the same curve's load minimum is the pull-off load 1.5πwR: this w is the Γ of Thornton & Ning
    p_min = minimize_scalar(load, bounds=(a_off, 10 * a_scale), method="bounded", options={"xatol": 1e-14}).fun
    assert p_min == pytest.approx(contact.pull_off_load(r, w), rel=1e-8)
    ddelta = lambda a: 2.0 * a / r - math.sqrt(2.0 * math.pi * w / (3.0 * k * a))  # noqa: E731
    lost = quad(lambda a: -load(a) * ddelta(a), a_off, a_in, epsabs=0, epsrel=1e-12)[0]
    factor = lost / (w**5 * r**4 / e_star**2) ** (1.0 / 3.0)
    assert factor == pytest.approx(peers.JKR_SEPARATION_FACTOR_INTEGRATED, abs=1e-4)
    assert factor == pytest.approx(peers.THORNTON_NING_SEPARATION_FACTOR, rel=1e-3)
    assert math.sqrt(2.0 * factor / (4.0 * math.pi / 3.0)) == pytest.approx(
        peers.THORNTON_NING_STICKING_FACTOR, rel=1e-4
    )
    # and the energy balance (1/2) M v_s² = W_s that the two published constants express
    vs = peers.thornton_ning_sticking_velocity(w, r, BALL3.mass, e_star)
    ws = peers.thornton_ning_separation_energy(w, r, e_star)
    assert 0.5 * BALL3.mass * vs**2 == pytest.approx(ws, rel=2e-4)


# ---------------------------------------------------------------- Thornton & Ning: limits and scaling


def test_restitution_limits():
    vs = peers.thornton_ning_sticking_velocity(W_PAPER, BALL3.radius, BALL3.mass, E_STAR)
    speeds = np.array([0.0, 0.5 * vs, vs, vs * (1 + 1e-8), 2 * vs, 1e3 * vs, 1e8 * vs])
    e = peers.thornton_ning_restitution(speeds, vs)
    assert e[0] == e[1] == e[2] == 0.0  # sticks at and below v_s
    assert e[3] == pytest.approx(math.sqrt(2e-8), rel=1e-6)  # √(2ε) just above: no cancellation
    assert e[4] == pytest.approx(math.sqrt(0.75))
    assert 1.0 - e[5] == pytest.approx(0.5e-6, rel=1e-5)  # e → 1 − (v_s/v)²/2
    assert e[6] == pytest.approx(1.0, abs=2e-16)
    assert np.all(np.diff(e) >= 0)
    # the rebound keeps the kinetic energy less the separation work
    v = 2 * vs
    ws = peers.thornton_ning_separation_energy(W_PAPER, BALL3.radius, E_STAR)
    ke_out = 0.5 * BALL3.mass * (v * peers.thornton_ning_restitution(v, vs)) ** 2
    assert ke_out == pytest.approx(0.5 * BALL3.mass * v**2 - ws, rel=1e-3)


positive = st.floats(min_value=1e-3, max_value=1e3)


@settings(max_examples=50, deadline=None)
@given(lam=positive, w=st.floats(1e-3, 1.0), r=st.floats(1e-4, 1e-1), rho=st.floats(1e2, 2e4), es=st.floats(1e5, 1e10))
def test_sticking_velocity_scaling(lam, w, r, rho, es):
    def vs(w_, r_, rho_, es_):
        return peers.thornton_ning_sticking_velocity(w_, r_, rho_ * 4.0 / 3.0 * math.pi * r_**3, es_)

    base = vs(w, r, rho, es)
    assert vs(lam * w, r, rho, es) / base == pytest.approx(lam ** (5 / 6), rel=1e-9)
    assert vs(w, lam * r, rho, es) / base == pytest.approx(lam ** (-5 / 6), rel=1e-9)  # ρ fixed: M ∝ R³
    assert vs(w, r, lam * rho, es) / base == pytest.approx(lam ** (-1 / 2), rel=1e-9)
    assert vs(w, r, rho, lam * es) / base == pytest.approx(lam ** (-1 / 3), rel=1e-9)
    lv = peers.log_thornton_ning_sticking_velocity(w, r, rho * 4.0 / 3.0 * math.pi * r**3, es)
    assert math.exp(lv) == pytest.approx(base, rel=1e-12)


def test_vectorised_over_table_i():
    ind = list(CATALOG.values())
    r = np.array([i.radius for i in ind])
    m = np.array([i.mass for i in ind])
    vs = peers.thornton_ning_sticking_velocity(W_PAPER, r, m, E_STAR)
    h = peers.thornton_ning_critical_height(W_PAPER, r, m, E_STAR)
    assert vs.shape == h.shape == (10,)
    for i, one in enumerate(ind):
        assert vs[i] == pytest.approx(peers.thornton_ning_sticking_velocity(W_PAPER, one.radius, one.mass, E_STAR))
    np.testing.assert_allclose(h, vs**2 / (2 * STANDARD_GRAVITY), rtol=1e-12)


# ---------------------------------------------------------------- viscoelastic: the force


def test_force_reduces_to_hertz_and_vanishes_where_the_contact_ends():
    d, r = 1e-4, BALL3.radius
    hertz = 4.0 / 3.0 * E_STAR * math.sqrt(r) * d**1.5
    assert ve.contact_force(d, 0.3, r, E_STAR, 0.0) == pytest.approx(hertz, rel=1e-14)
    a = 5e-5
    assert ve.contact_force(d, 0.3, r, E_STAR, a) == pytest.approx(hertz * (1 + 1.5 * a * 0.3 / d), rel=1e-14)
    assert ve.contact_force(d, -d / (1.5 * a), r, E_STAR, a) == pytest.approx(0.0, abs=1e-15)
    assert ve.contact_force(d, -2 * d / (1.5 * a), r, E_STAR, a) < 0  # would pull: the contact has ended
    # Brilliantov's 2Y√R/(3(1 − ν²)) for two like spheres is (4/3)E* with 1/E* = 2(1 − ν²)/Y
    y, nu = 2e11, 0.3
    assert 2 * y / (3 * (1 - nu**2)) == pytest.approx(4.0 / 3.0 / (2 * (1 - nu**2) / y))


def test_beta_by_hand():
    a = 5.2e-5
    b = 1.5 * a * (4.0 / 3.0 * E_STAR * math.sqrt(2e-3) / 0.262e-3) ** 0.4
    assert ve.beta(a, BALL3.radius, BALL3.mass, E_STAR) == pytest.approx(b, rel=1e-12)
    assert b == pytest.approx(0.184, rel=2e-3)  # 1.5 × 5.2e-5 s × (2.70e8)^(2/5)
    assert ve.beta(0.0, BALL3.radius, BALL3.mass, E_STAR) == 0.0


# ---------------------------------------------------------------- viscoelastic: reduced ODE vs SI ODE


def test_reduced_integration_equals_the_si_equation_of_motion():
    """M δ'' = −F(δ, δ') in SI with :func:`contact_force`, stopped at F = 0, as the reduced ODE."""
    a, v0, r, m = 5.2e-5, 1.0, BALL3.radius, BALL3.mass

    def rhs(_t, y):
        return [y[1], -ve.contact_force(max(y[0], 0.0), y[1], r, E_STAR, a) / m]

    def ends(_t, y):
        return y[0] + 1.5 * a * y[1]

    ends.terminal, ends.direction = True, -1
    sol = solve_ivp(rhs, (0, 1e-2), [0.0, v0], method="DOP853", rtol=1e-10, atol=1e-16, events=ends)
    e_si = -sol.y_events[0][0][1] / v0
    assert e_si == pytest.approx(ve.restitution_integrated(v0, a, r, m, E_STAR), rel=1e-7)
    delta0 = (m * v0**2 / (4.0 / 3.0 * E_STAR * math.sqrt(r))) ** 0.4
    x2 = ve.beta(a, r, m, E_STAR) * v0**0.2
    assert sol.t_events[0][0] == pytest.approx(ve.integrate_reduced(x2).duration * delta0 / v0, rel=1e-6)


def test_elastic_limit_is_the_hertz_impact():
    c = ve.integrate_reduced(0.0)
    assert c.restitution == pytest.approx(1.0, abs=1e-9)
    assert c.max_penetration == pytest.approx(1.25**0.4, rel=1e-9)  # δmax = (15Mv²/(16E*√R))^(2/5)
    assert c.duration == pytest.approx(2 * HERTZ_HALF_TIME_FACTOR * 1.25**0.4, rel=1e-8)
    assert c.end_penetration == pytest.approx(0.0, abs=1e-8)


def test_contact_ends_before_the_ball_leaves_the_surface():
    c = ve.integrate_reduced(0.2)
    assert c.end_penetration > 0.05  # F = 0 with δ > 0: the rubber lags behind the ball
    assert c.max_penetration < 1.25**0.4
    assert c.duration < 2 * HERTZ_HALF_TIME_FACTOR * 1.25**0.4


# ---------------------------------------------------------------- viscoelastic: the Padé approximant


def test_pade_coefficients_reproduce_the_published_series():
    a1, (b1, b2, b3, b4) = ve.PADE_A1, ve.PADE_B
    assert ve.C1 == pytest.approx(1.15344, abs=1e-5)
    assert b1 == a1
    assert b2 == pytest.approx(ve.C1, abs=1e-5)  # x²: −C1
    assert a1 * b2 - b3 == pytest.approx(0.0, abs=2e-6)  # no x³ term
    x4 = -b4 + a1 * b3 + b2**2 - a1**2 * b2  # x⁴ coefficient of the Taylor series
    assert x4 == pytest.approx(ve.C2, abs=1e-4)


def test_integrated_small_damping_has_the_published_slope():
    # an independent check of β's definition (the 3/2) against C1
    for x2 in (1e-4, 1e-3):
        e = ve.integrate_reduced(x2).restitution
        assert (1 - e) / x2 == pytest.approx(ve.C1 - ve.C2 * x2, abs=2 * x2)
    e = ve.integrate_reduced(0.01).restitution
    assert e == pytest.approx(1 - ve.C1 * 0.01 + ve.C2 * 1e-4, abs=1e-5)


# A [s] for a ball-3-like steel ball on the paper's rubber.  5.2e-5 s makes e(2 m/s) = 0.79 = √α0, the
# paper's resilience at its typical impact speed (h ≈ 0.2 m); 2.0e-5 s gives e = 0.95-0.94 at the low end,
# 1.2e-4 s e = 0.74-0.51: the range a rubber's rebound covers.
A_VALUES = {"weak": 2.0e-5, "alpha0": 5.2e-5, "strong": 1.2e-4}


@pytest.mark.parametrize("name", list(A_VALUES))
def test_pade_matches_the_integrated_restitution_within_one_percent(name):
    a = A_VALUES[name]
    speeds = np.geomspace(0.1, 10.0, 9)
    reference = ve.restitution_integrated(speeds, a, BALL3.radius, BALL3.mass, E_STAR)
    pade = ve.restitution_pade(speeds, ve.beta(a, BALL3.radius, BALL3.mass, E_STAR))
    np.testing.assert_allclose(pade, reference, rtol=1e-2)
    assert np.all(np.diff(reference) < 0)  # rubber is less resilient the harder it is hit
    assert np.all(np.diff(pade) < 0)
    if name == "alpha0":
        e2 = ve.restitution_integrated(2.0, a, BALL3.radius, BALL3.mass, E_STAR)
        assert e2**2 == pytest.approx(PAPER.alpha0, abs=0.005)


def test_pade_is_one_percent_down_to_e_045_and_overestimates_beyond():
    for x2 in (0.05, 0.2, 0.5, 0.8):
        ref = ve.integrate_reduced(x2).restitution
        approx = ve.restitution_pade(1.0, x2)
        assert ref >= 0.45
        assert approx == pytest.approx(ref, rel=1e-2)
    ref = ve.integrate_reduced(2.0).restitution  # e = 0.21: the approximant is 4 % high there
    assert 0.02 < ve.restitution_pade(1.0, 2.0) / ref - 1 < 0.06


@settings(max_examples=50, deadline=None)
@given(speed=st.floats(0.0, 1e3), b=st.floats(0.0, 10.0))
def test_pade_is_a_restitution(speed, b):
    e = ve.restitution_pade(speed, b)
    assert 0.0 < e <= 1.0


# ---------------------------------------------------------------- domain errors name the parameter


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: peers.thornton_ning_sticking_velocity(-1.0, 1e-3, 1e-4, 1e6), "w"),
        (lambda: peers.thornton_ning_sticking_velocity(0.02, 0.0, 1e-4, 1e6), "radius"),
        (lambda: peers.thornton_ning_sticking_velocity(0.02, 1e-3, float("nan"), 1e6), "mass"),
        (lambda: peers.thornton_ning_sticking_velocity(0.02, 1e-3, 1e-4, -1.0), "reduced_modulus"),
        (lambda: peers.log_thornton_ning_sticking_velocity(0.0, 1e-3, 1e-4, 1e6), "w"),
        (lambda: peers.thornton_ning_critical_height(0.02, 1e-3, 1e-4, 1e6, g=0.0), "g"),
        (lambda: peers.thornton_ning_separation_energy(0.02, 1e-3, float("inf")), "reduced_modulus"),
        (lambda: peers.thornton_ning_restitution(-1.0, 1e-3), "speed"),
        (lambda: peers.thornton_ning_restitution(1.0, -1e-3), "sticking_velocity"),
        (lambda: peers.reduced_modulus(1e6, 0.6), "poisson"),
        (lambda: peers.reduced_modulus(0.0, 0.5), "young_modulus"),
        (lambda: peers.effective_density(1e-3, "heavy"), "mass"),
        (lambda: ve.contact_force(-1e-6, 0.0, 1e-3, 1e6, 1e-5), "penetration"),
        (lambda: ve.contact_force(1e-6, float("nan"), 1e-3, 1e6, 1e-5), "penetration_rate"),
        (lambda: ve.contact_force(1e-6, 0.0, 1e-3, 1e6, -1e-5), "dissipative_constant"),
        (lambda: ve.beta(-1e-5, 1e-3, 1e-4, 1e6), "dissipative_constant"),
        (lambda: ve.beta(1e-5, 1e-3, 0.0, 1e6), "mass"),
        (lambda: ve.log_beta(0.0, 1e-3, 1e-4, 1e6), "dissipative_constant"),
        (lambda: ve.restitution_pade(-0.1, 0.1), "speed"),
        (lambda: ve.restitution_pade(0.1, -0.1), "beta"),
        (lambda: ve.integrate_reduced(-0.1), "x2"),
        (lambda: ve.integrate_reduced(0.1, rtol=0.1), "rtol"),
        (lambda: ve.restitution_integrated(1.0, 1e-5, -1e-3, 1e-4, 1e6), "radius"),
    ],
)
def test_domain_errors_name_the_parameter(call, parameter):
    with pytest.raises(DomainError) as info:
        call()
    assert info.value.parameter == parameter
    assert str(info.value).startswith(f"{parameter}: ")
