"""Physics of a drop (reboundfit.simulation.dynamics): Hertz limits, talc resilience, the energy budget,
the critical height, and the hard cases named one by one; for the default integrator ("auto": exact
phases + all drops integrated together) and, where it matters, solve_ivp's DOP853."""

import math

import numpy as np
import pytest

from reboundfit.catalog import CATALOG
from reboundfit.equations import contact as kinetics
from reboundfit.equations.model import indenter_critical_height
from reboundfit.params import PAPER
from reboundfit.simulation import contact as sim_contact
from reboundfit.simulation import dynamics, effects
from reboundfit.units import HERTZ_CONSTANT_EXACT, HERTZ_HALF_TIME_FACTOR, STANDARD_GRAVITY

G = STANDARD_GRAVITY
K = PAPER.elastic_constant
E_STAR = 0.75 * K
BALL3 = CATALOG["ball3"]
ADH = (PAPER.w, PAPER.k, PAPER.n)


def model(ind=BALL3, **kw):
    base = dict(mass=ind.mass, radius=ind.radius, elastic_constant=K, rtol=1e-10)
    base.update(kw)
    return dynamics.DropModel(**base)


def adhesive(ind=BALL3, **kw):
    return model(ind, alpha0=PAPER.alpha0, adhesion=ADH, **kw)


def rel_residual(d):
    e = d.contact.energy
    return e["residual_J"] / e["kinetic_in_J"]


@pytest.fixture(scope="module")
def hc_ball3():
    return dynamics.critical_height(adhesive(rtol=1e-10), tolerance=1e-9)


# --- no effects: elastic Hertz ---------------------------------------------------------------


@pytest.mark.parametrize("method", ["auto", "DOP853"])
@pytest.mark.parametrize("h", [1e-4, 0.01, 0.1, 3.0])
def test_no_effects_is_elastic_hertz(h, method):
    d = dynamics.simulate_drop(model(method=method), h)
    v = math.sqrt(2 * G * h)
    dmax = (15 * BALL3.mass * v**2 / (16 * E_STAR * math.sqrt(BALL3.radius))) ** 0.4
    assert d.rebound_height / h == pytest.approx(1.0, rel=1e-8)
    assert d.contact.max_penetration == pytest.approx(dmax, rel=1e-8)
    assert d.contact.max_contact_radius == pytest.approx(math.sqrt(BALL3.radius * dmax), rel=1e-8)
    # The exact Hertz contact time 2.9432 δ_max/v (the paper's 3.29 is Leroy's approximation).
    assert d.contact.contact_time == pytest.approx(2 * HERTZ_HALF_TIME_FACTOR * dmax / v, rel=1e-8)
    assert 2 * HERTZ_HALF_TIME_FACTOR == pytest.approx(2.9432, abs=1e-4)
    e = d.contact.energy
    assert e["bulk_loss_J"] == e["crack_drag_J"] == e["interface_work_J"] == 0.0


def test_hertz_contact_time_matches_the_exact_constant_of_eq_11():
    # T = c (M²/(E*² R v))^(1/5) with c = HERTZ_CONSTANT_EXACT (2.8683) is the same exact time.
    h = 0.05
    d = dynamics.simulate_drop(model(), h)
    v = math.sqrt(2 * G * h)
    t = HERTZ_CONSTANT_EXACT * (BALL3.mass**2 / (E_STAR**2 * BALL3.radius * v)) ** 0.2
    assert d.contact.contact_time == pytest.approx(t, rel=1e-8)


# --- bulk_loss ----------------------------------------------------------------------------------


@pytest.mark.parametrize("h", [1e-4, 0.02, 0.5, 20.0])
def test_talc_bulk_loss_gives_alpha0_at_every_height(h):
    d = dynamics.simulate_drop(model(alpha0=PAPER.alpha0, rtol=1e-9), h)
    assert d.rebound_height / h == pytest.approx(PAPER.alpha0, rel=1e-6)
    e = d.contact.energy
    assert e["bulk_loss_J"] == pytest.approx((1 - PAPER.alpha0) * e["kinetic_in_J"], rel=1e-8)


def test_bulk_loss_elastic_energy_at_turnaround_is_sqrt_alpha0_mgh_as_eqs_8_9_assume():
    from reboundfit.equations.impact import max_contact_radius, max_penetration

    h = 0.1
    d = dynamics.simulate_drop(model(alpha0=PAPER.alpha0), h)
    # Eqs 8-9 (ε with α0^(1/2)) give exactly the dynamics' a_max and δ_max.
    assert d.contact.max_penetration == pytest.approx(
        max_penetration(h, BALL3.mass, BALL3.radius, K, PAPER.alpha0), rel=1e-8
    )
    assert d.contact.max_contact_radius == pytest.approx(
        max_contact_radius(h, BALL3.mass, BALL3.radius, K, PAPER.alpha0), rel=1e-8
    )
    stored = 0.4 * K * math.sqrt(BALL3.radius) * d.contact.max_penetration**2.5
    assert stored == pytest.approx(math.sqrt(PAPER.alpha0) * BALL3.mass * G * h, rel=1e-8)


def test_gravity_in_contact_talc_shifts_resilience_by_the_weight_work():
    # Energy: α0 (Mgh + Mgδ_max) is returned, Mgδ_max climbed back: h'/h = α0 − (1 − α0) δ_max/h.
    h = 0.01
    d = dynamics.simulate_drop(model(alpha0=PAPER.alpha0, gravity_in_contact=True), h)
    expect = PAPER.alpha0 - (1 - PAPER.alpha0) * d.contact.max_penetration / h
    assert d.rebound_height / h == pytest.approx(expect, rel=1e-8)
    assert d.rebound_height / h < PAPER.alpha0 - 1e-4
    assert abs(rel_residual(d)) < 1e-9


# --- adhesion ------------------------------------------------------------------------------------


def test_adhesion_has_a_critical_height(hc_ball3):
    hc = hc_ball3.critical_height
    assert dynamics.simulate_drop(adhesive(), 0.99 * hc).stuck
    assert not dynamics.simulate_drop(adhesive(), 1.01 * hc).stuck
    # Same order as Eq 17 (its ⟨V⟩ = a_max/τ approximation overestimates h_c for ball 3).
    ratio = hc / indenter_critical_height(BALL3, PAPER)
    assert 0.5 < ratio < 0.8


def test_rebound_above_hc_is_monotone_below_talc_and_tends_to_alpha0(hc_ball3):
    hc = hc_ball3.critical_height
    hs = hc * np.geomspace(1.01, 1e4, 9)
    ratios = np.array([dynamics.simulate_drop(adhesive(rtol=1e-8), h).rebound_height / h for h in hs])
    assert np.all(np.diff(ratios * hs) > 0)  # h' increases with h
    assert np.all(np.diff(ratios) > 0)  # h'/h increases towards α0
    assert np.all(ratios < PAPER.alpha0)
    assert ratios[-1] > 0.97 * PAPER.alpha0  # slowly: Eq 22 gives 1 − (h_c/h)^(1−β) = 0.982 at 1e4 h_c


@pytest.mark.parametrize("rtol", [1e-5, 1e-8, 1e-11])
@pytest.mark.parametrize("factor", [0.5, 1.5, 30.0])
def test_energy_budget_closes_to_the_solver_tolerance(hc_ball3, rtol, factor):
    d = dynamics.simulate_drop(adhesive(rtol=rtol), factor * hc_ball3.critical_height)
    assert abs(rel_residual(d)) < 30 * rtol
    e = d.contact.energy
    assert all(math.isfinite(x) for x in e.values())
    if not d.stuck:
        assert e["elastic_stored_J"] == 0.0
        # The interface work is exactly w π a_max² once the edge has receded to a = 0.
        assert e["interface_work_J"] == pytest.approx(
            PAPER.w * math.pi * d.contact.max_contact_radius**2, rel=30 * rtol
        )


def test_energy_budget_closes_with_gravity_and_a_rayleigh_cap(hc_ball3):
    c_r = effects.rayleigh_speed(PAPER.young_modulus, PAPER.poisson, 930.0)
    assert 10 < c_r < 20  # natural rubber: ~14 m/s
    h = 2 * hc_ball3.critical_height
    free = dynamics.simulate_drop(adhesive(rtol=1e-9, gravity_in_contact=True), h)
    capped = {}
    for cap in (1e4, c_r, 0.2):
        d = dynamics.simulate_drop(adhesive(rtol=1e-9, gravity_in_contact=True, rayleigh=cap), h)
        assert abs(rel_residual(d)) < 1e-7
        capped[cap] = d
    # A cap far above the crack speeds reached changes nothing measurable ...
    assert capped[1e4].rebound_height == pytest.approx(free.rebound_height, rel=1e-3)
    assert not capped[c_r].stuck
    # ... a cap of 0.2 m/s holds the edge back until the ball is pulled back down: it sticks.
    assert capped[0.2].stuck and capped[0.2].contact.energy["elastic_stored_J"] > 0


def test_jkr_energy_terms_are_consistent():
    # ∂U/∂δ = P and ∂U/∂(πa²) = G at fixed δ: the energy bookkeeping of the adhesion term (Eqs 3, 5).
    from reboundfit.equations.contact import energy_release_rate_at_penetration, load_from_penetration

    ku, r, a, d = 1.2e6, 2e-3, 3e-4, 2e-5
    geo = dict(radius=r, elastic_constant=ku)
    eps = 1e-9
    du_dd = (effects.jkr_elastic_energy(ku, r, a, d + eps) - effects.jkr_elastic_energy(ku, r, a, d - eps)) / (2 * eps)
    assert du_dd == pytest.approx(load_from_penetration(contact_radius=a, penetration=d, **geo), rel=1e-6)
    da = 1e-10
    du_da = (effects.jkr_elastic_energy(ku, r, a + da, d) - effects.jkr_elastic_energy(ku, r, a - da, d)) / (2 * da)
    g = energy_release_rate_at_penetration(contact_radius=a, penetration=d, **geo)
    assert du_da / (2 * math.pi * a) == pytest.approx(g, rel=1e-5)


def test_scaled_elastic_energy_is_the_jkr_energy_in_units_of_half_m_v2():
    """The dimensionless U the dynamics use is effects.jkr_elastic_energy / (½Mv²)."""
    m, v_in = BALL3.mass, 2.0
    sc = effects.scaled_contact(m, BALL3.radius, K, v_in, alpha0=None, adhesion=ADH, gravity=None)
    alpha, x = 0.9, 0.7
    si = effects.jkr_elastic_energy(K, BALL3.radius, alpha * sc.radius_scale, x * sc.length)
    assert effects.scaled_elastic_energy(1.0, alpha, x) == pytest.approx(si / sc.energy, rel=1e-12)


# --- switching an effect off removes its cost ------------------------------------------------


def test_talc_drop_never_builds_the_crack_equations(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the crack equations were touched by a talc drop")

    monkeypatch.setattr(kinetics, "crack_speed", boom)
    monkeypatch.setattr(effects, "scaled_adhesion", boom)
    monkeypatch.setattr(sim_contact, "receding_rhs", boom)
    monkeypatch.setattr(sim_contact, "_receding_field", boom)
    for method in ("auto", "DOP853"):
        d = dynamics.simulate_drop(model(alpha0=PAPER.alpha0, rtol=1e-8, method=method), 0.1)
        assert d.contact.end_phase == "unloading"
        assert d.rebound_height / 0.1 == pytest.approx(PAPER.alpha0, rel=1e-7)


def test_each_effect_costs_only_when_named():
    h = 0.2
    elastic = dynamics.simulate_drop(model(rtol=1e-8), h).contact
    talc = dynamics.simulate_drop(model(alpha0=PAPER.alpha0, rtol=1e-8), h).contact
    clean = dynamics.simulate_drop(adhesive(rtol=1e-8), h).contact
    # Bulk loss is a switch of modulus: no extra work for the integrator.
    assert talc.nfev <= 1.2 * elastic.nfev
    # Adhesion adds the receding phase with its four extra states.
    assert clean.nfev > 1.5 * talc.nfev
    assert talc.energy["crack_drag_J"] == talc.energy["interface_work_J"] == 0.0


# --- air drag -------------------------------------------------------------------------------------


@pytest.mark.parametrize("h", [0.05, 2.0, 50.0])
def test_air_drag_closed_forms_match_the_integrated_flight(h):
    vt2 = float(effects.terminal_speed_squared(BALL3.mass, BALL3.radius, 1.204, 0.47, G))
    v_closed = float(effects.fall_speed(h, G, vt2))
    assert dynamics.fall_with_drag(h, G, vt2, rtol=1e-11) == pytest.approx(v_closed, rel=1e-8)
    assert float(effects.rise_height(v_closed, G, vt2)) == pytest.approx(
        dynamics.rise_with_drag(v_closed, G, vt2, rtol=1e-11), rel=1e-8
    )
    assert v_closed < math.sqrt(2 * G * h)
    # Negligible drag recovers the ballistic limits.
    assert float(effects.fall_speed(h, G, 1e30)) == pytest.approx(math.sqrt(2 * G * h), rel=1e-12)
    assert float(effects.rise_height(3.0, G, 1e30)) == pytest.approx(9.0 / (2 * G), rel=1e-12)


def test_air_drag_energy_is_accounted():
    vt2 = float(effects.terminal_speed_squared(BALL3.mass, BALL3.radius, 1.204, 0.47, G))
    h = 1.0
    d = dynamics.simulate_drop(model(alpha0=PAPER.alpha0, terminal_speed2=vt2), h)
    e = d.contact.energy
    # Mgh = air losses (both flights) + bulk loss + Mgh'.
    assert BALL3.mass * G * h == pytest.approx(
        d.air_drag + e["bulk_loss_J"] + BALL3.mass * G * d.rebound_height, rel=1e-8
    )
    assert d.air_drag > 0


# --- hard cases -----------------------------------------------------------------------------------


def test_hard_case_separation_as_a_goes_to_zero_is_clean(hc_ball3):
    # G ~ 1/a and V → ∞ at separation: the Sundman time keeps every rate bounded.
    d = dynamics.simulate_drop(adhesive(rtol=1e-10), 3 * hc_ball3.critical_height, record=True)
    c = d.contact.series.columns
    assert d.contact.end_phase == "receding" and not d.stuck
    assert c["contact_radius_m"][-1] == 0.0
    for values in c.values():
        assert np.all(np.isfinite(values))
    assert d.contact.nfev < 2500  # no collapse of the step size
    assert max(abs(x) for x in c["residual_J"]) / c["kinetic_J"][0] < 1e-8


def test_hard_case_drop_just_above_and_below_hc(hc_ball3):
    hc = hc_ball3.critical_height
    up = dynamics.simulate_drop(adhesive(rtol=1e-10), 1.0001 * hc)
    down = dynamics.simulate_drop(adhesive(rtol=1e-10), 0.9999 * hc)
    assert not up.stuck and 0 < up.rebound_height < 1e-4 * hc
    assert down.stuck and down.rebound_height == 0.0
    assert abs(rel_residual(up)) < 1e-8 and abs(rel_residual(down)) < 1e-8
    assert down.contact.energy["elastic_stored_J"] > 0


def test_hard_case_drop_at_1e3_hc(hc_ball3):
    h = 1e3 * hc_ball3.critical_height
    d = dynamics.simulate_drop(adhesive(rtol=1e-9), h)
    assert 0.9 * PAPER.alpha0 < d.rebound_height / h < PAPER.alpha0
    assert abs(rel_residual(d)) < 1e-7


@pytest.mark.parametrize(("radius", "mass"), [(1e-5, 3.3e-11), (0.05, 4.0)], ids=["tiny_ball", "huge_ball"])
def test_hard_case_tiny_and_huge_balls(radius, mass):
    from reboundfit.catalog import Indenter

    ind = Indenter("x", 2 * radius, mass)
    m = adhesive(ind, rtol=1e-8)
    search = dynamics.critical_height(m, tolerance=1e-5)
    hc = search.critical_height
    assert math.isfinite(hc) and hc > 0
    assert 0.1 < hc / search.estimate < 10  # the same order as Eq 17
    for f, stuck in ((0.5, True), (2.0, False), (100.0, False)):
        d = dynamics.simulate_drop(m, f * hc)
        assert d.stuck is stuck
        assert abs(rel_residual(d)) < 1e-6


@pytest.mark.parametrize("n", [0.1, 1.5])
def test_hard_case_extreme_crack_exponents(n):
    # k chosen so that Eq 17 gives h_c = 84 mm for ball 3 whatever n.
    p0 = PAPER.with_(n=n)
    kw = p0.kw * (0.084 / indenter_critical_height(BALL3, p0)) ** ((6 - 3 * n) / 10)
    m = model(alpha0=PAPER.alpha0, adhesion=(PAPER.w, kw / PAPER.w, n), rtol=1e-8)
    search = dynamics.critical_height(m, tolerance=1e-4)
    hc = search.critical_height
    # h_c ∝ (drag prefactor)^(10/(6−3n)): compare the prefactors, not h_c (the exponent is 6.7 at n = 1.5).
    assert 0.3 < (hc / 0.084) ** ((6 - 3 * n) / 10) < 3
    for f in (0.9, 1.1, 10.0):
        d = dynamics.simulate_drop(m, f * hc)
        assert d.stuck is (f < 1)
        assert abs(rel_residual(d)) < 1e-6
        assert d.contact.nfev < 5000


def test_hard_case_bad_heights_are_refused():
    from reboundfit.diagnostics import DomainError

    for h in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(DomainError, match="drop_height"):
            dynamics.simulate_drop(model(), h)


def test_critical_height_needs_adhesion():
    from reboundfit.diagnostics import DomainError

    with pytest.raises(DomainError, match="adhesion"):
        dynamics.critical_height(model(alpha0=PAPER.alpha0))


def test_dynamic_to_eq17_critical_height_ratio_is_the_same_for_every_indenter():
    # The dynamics replace the paper's ⟨V⟩ = a_max/τ by the integrated crack kinetics: for n = 0.55 the
    # ratio of critical heights is 0.643 (README), and the same for light, heavy, narrow and wide indenters,
    # since both models scale alike with R and M.
    ratios = []
    for name in ("ball1", "ball6", "projectile4"):
        ind = CATALOG[name]
        hc = dynamics.critical_height(adhesive(ind, rtol=1e-9), tolerance=1e-6).critical_height
        ratios.append(hc / indenter_critical_height(ind, PAPER))
    assert ratios == pytest.approx([0.643] * 3, abs=0.002)
    assert max(ratios) - min(ratios) < 0.002


# --- the default integrator against solve_ivp -------------------------------------------------


def test_auto_at_rtol_1e6_matches_an_rtol_1e10_reference(hc_ball3):
    """|Δh'|/h ≤ 1e-5 for a 300-drop adhesive batch of ball 3 at rtol 1e-6 (issue 10, item 3)."""
    heights = list(hc_ball3.critical_height * np.geomspace(1.001, 30.0, 300))
    fast = dynamics.simulate_drops([adhesive(rtol=1e-6)] * 300, heights)
    picks = range(0, 300, 15)
    ref = [dynamics.simulate_drop(adhesive(rtol=1e-10, method="DOP853"), heights[i]) for i in picks]
    err = [abs(fast[i].rebound_height - r.rebound_height) / heights[i] for i, r in zip(picks, ref, strict=True)]
    assert max(err) <= 1e-5
    assert max(abs(rel_residual(d)) for d in fast) < 30 * 1e-6


def test_batch_mixes_effects_and_matches_single_drops():
    """A batch with talc, adhesive and gravity drops gives each drop what it gives alone."""
    models = [model(alpha0=PAPER.alpha0), adhesive(), adhesive(gravity_in_contact=True), model()]
    heights = [0.1, 0.2, 0.05, 0.3]
    together = dynamics.simulate_drops(models, heights)
    for m, h, d in zip(models, heights, together, strict=True):
        alone = dynamics.simulate_drop(m, h)
        assert d.rebound_height == pytest.approx(alone.rebound_height, rel=1e-12, abs=1e-15)
        ref = dynamics.simulate_drop(dynamics.DropModel(**{**m.__dict__, "method": "DOP853"}), h)
        assert d.rebound_height == pytest.approx(ref.rebound_height, rel=1e-7, abs=1e-12)


def test_critical_heights_in_lockstep_equal_the_single_searches_and_solve_ivp():
    models = [adhesive(CATALOG[name], rtol=1e-9) for name in ("ball1", "ball6")]
    together = dynamics.critical_heights(models, tolerance=1e-7)
    for m, t in zip(models, together, strict=True):
        alone = dynamics.critical_height(m, tolerance=1e-7)
        assert t.critical_height == alone.critical_height
        ref = dynamics.critical_height(dynamics.DropModel(**{**m.__dict__, "method": "DOP853"}), tolerance=1e-7)
        assert t.critical_height == pytest.approx(ref.critical_height, rel=1e-6)
        assert t.high / t.low - 1 <= 1e-7
