"""The ``viscoelastic_loss`` effect of ``rebound simulate`` (issue 12 item 2).

The dynamics against the equations' own e(v) (integrated and Padé), the end of the contact at F = 0
with δ > 0, the energy budget, the A → 0 limit, the combination with adhesion, gravity and air drag,
both integrators, the energy-balance fidelity, the scene's refusals, and that a scene without the
effect never touches the viscoelastic equations.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import DomainError, InputError
from reboundfit.equations import viscoelastic as ve
from reboundfit.run.simulate import write_simulation
from reboundfit.simulation import closed_form as eb
from reboundfit.simulation import contact, dynamics, effects, runner
from reboundfit.simulation.scene import load_scene, parse_scene

SCENES = Path(__file__).resolve().parents[1] / "sample_data" / "scenes"
BALL3 = CATALOG["ball3"]
E, NU = 0.89e6, 0.5
E_STAR = E / (1.0 - NU**2)
K = 4.0 / 3.0 * E_STAR
A = 5.2e-5  # s: e(2 m/s)² ≈ 0.625 for ball 3 (tests/test_equations_viscoelastic.py)
ADH = (35.15 / 1440.0, 1440.0, 0.55)
G = 9.80665
HEIGHTS = (1e-4, 1e-3, 0.01, 0.1, 0.5, 2.0)


def model(**kw):
    base = {"mass": BALL3.mass, "radius": BALL3.radius, "elastic_constant": K, "dissipative_constant": A}
    base.update(kw)
    return dynamics.DropModel(**base)


def e_integrated(v, a=A):
    return ve.restitution_integrated(
        speed=v, dissipative_constant=a, radius=BALL3.radius, mass=BALL3.mass, reduced_modulus=E_STAR, rtol=1e-12
    )


def beta(a=A):
    return ve.beta(dissipative_constant=a, radius=BALL3.radius, mass=BALL3.mass, reduced_modulus=E_STAR)


def scene(effects_, rubber=None, fidelity="dynamics", indenters=None, **sim):
    data = {
        "rubber": {"young_modulus": E, "poisson": NU, "dissipative_constant_s": A} if rubber is None else rubber,
        "adhesion": {"kw": 35.15, "k": 1440, "n": 0.55},
        "simulation": {"fidelity": fidelity, "effects": list(effects_), **sim},
        "indenter": indenters or [{"name": "ball3", "surface": "talc", "drop_heights_mm": [10, 100, 1000]}],
    }
    return parse_scene(data, "test-scene")


# ---------------------------------------------------------------- the talc rebound is e(v)²


@pytest.mark.parametrize("method", ["auto", "DOP853"])
def test_talc_rebound_is_the_integrated_restitution_squared(method):
    drops = dynamics.simulate_drops([model(rtol=1e-10, method=method)] * len(HEIGHTS), list(HEIGHTS))
    for h, d in zip(HEIGHTS, drops, strict=True):
        e = e_integrated(math.sqrt(2 * G * h))
        assert d.rebound_height / h == pytest.approx(e**2, rel=1e-7)
        assert d.contact.exit_speed / d.impact_speed == pytest.approx(e, rel=1e-7)
    ratios = [d.rebound_height / h for h, d in zip(HEIGHTS, drops, strict=True)]
    assert np.all(np.diff(ratios) < 0)  # the rate dependence: harder hits lose more


def test_talc_rebound_is_within_one_percent_of_the_pade_restitution():
    hs = np.geomspace(0.1 / (2 * G) * 0.1, 10.0**2 / (2 * G), 9)  # v from 0.1 to 10 m/s
    drops = dynamics.simulate_drops([model(rtol=1e-9)] * hs.size, list(hs))
    e_dyn = np.array([d.contact.exit_speed / d.impact_speed for d in drops])
    e_pade = ve.restitution_pade(speed=np.sqrt(2 * G * hs), beta=beta())
    assert e_dyn.min() > 0.45  # where the approximant is valid
    np.testing.assert_allclose(e_pade, e_dyn, rtol=1e-2)


def test_scaled_damping_is_mueller_poeschel_beta():
    v = 1.7
    sc = effects.scaled_contact(BALL3.mass, BALL3.radius, K, v, alpha0=None, adhesion=None, gravity=None,
                                dissipative_constant=A)  # fmt: skip
    assert sc.damping == pytest.approx(0.8**0.4 * beta() * v**0.2, rel=1e-12)


# ---------------------------------------------------------------- the end of the contact, the budget


def _si_reference(v0, a=A, gravity=0.0):
    """M δ'' = −F + Mg with :func:`ve.contact_force`, plus the work of its dissipative part, to F = 0."""
    r, m = BALL3.radius, BALL3.mass

    def rhs(_t, y):
        d, u, _w = y
        f = ve.contact_force(max(d, 0.0), u, r, E_STAR, a)
        f_el = ve.contact_force(max(d, 0.0), 0.0, r, E_STAR, a)
        return [u, -f / m + gravity, (f - f_el) * u]

    def ends(_t, y):
        return y[0] + 1.5 * a * y[1] if y[1] < 0 else 1.0

    ends.terminal, ends.direction = True, -1
    sol = solve_ivp(rhs, (0, 1e-1), [0.0, v0, 0.0], method="DOP853", rtol=1e-12, atol=1e-20, events=ends)
    return sol.y_events[0][0]


@pytest.mark.parametrize("method", ["auto", "DOP853"])
def test_contact_ends_at_zero_force_with_the_surface_lagging_and_the_budget_closes(method):
    h = 0.2
    d = dynamics.simulate_drop(model(rtol=1e-10, method=method), h)
    c = d.contact
    v = d.impact_speed
    delta_end, u_end, w_contact = _si_reference(v)
    assert c.end_penetration > 0.05 * c.max_penetration  # F = 0 while δ > 0
    assert c.end_penetration == pytest.approx(delta_end, rel=1e-7)
    assert c.exit_speed == pytest.approx(-u_end, rel=1e-8)
    assert ve.contact_force(c.end_penetration, -c.exit_speed, BALL3.radius, E_STAR, A) == pytest.approx(
        0.0, abs=1e-6 * ve.contact_force(c.max_penetration, 0.0, BALL3.radius, E_STAR, A)
    )
    # viscous_loss_J: the dissipative work in contact plus the free recovery of the lagging surface
    recovery = 0.4 * K * math.sqrt(BALL3.radius) * delta_end**2.5
    en = c.energy
    assert en["viscous_loss_J"] == pytest.approx(w_contact + recovery, rel=1e-7)
    assert recovery > 0.005 * en["viscous_loss_J"]
    half_mv2 = 0.5 * BALL3.mass * v**2
    assert en["kinetic_in_J"] == pytest.approx(half_mv2, rel=1e-14)
    assert en["kinetic_out_J"] == pytest.approx(0.5 * BALL3.mass * c.exit_speed**2, rel=1e-12)
    assert en["kinetic_in_J"] == pytest.approx(en["kinetic_out_J"] + en["viscous_loss_J"], rel=1e-9)
    assert abs(en["residual_J"]) < 1e-9 * half_mv2
    assert en["bulk_loss_J"] == en["crack_drag_J"] == en["elastic_stored_J"] == 0.0


@settings(max_examples=25, deadline=None)
@given(a=st.floats(1e-8, 1e-3), h=st.floats(1e-4, 2.0))
def test_any_talc_drop_loses_energy_to_the_viscous_force_only(a, h):
    weak, strong = dynamics.simulate_drops(
        [model(dissipative_constant=a, rtol=1e-9), model(dissipative_constant=2 * a, rtol=1e-9)], [h, h]
    )
    for d in (weak, strong):
        en = d.contact.energy
        assert 0.0 < d.rebound_height < h
        assert en["viscous_loss_J"] > 0.0
        assert abs(en["residual_J"]) < 1e-7 * en["kinetic_in_J"]
        assert 0.0 < d.contact.end_penetration < d.contact.max_penetration
    assert strong.rebound_height < weak.rebound_height


def test_recorded_time_series_ends_at_zero_force_and_closes(tmp_path):
    s = scene(["viscoelastic_loss"], indenters=[{"name": "ball3", "surface": "talc", "drop_heights_mm": [200]}])
    result = runner.simulate_scene(s)
    cols = {k: np.asarray(v) for k, v in result.series.columns.items()}
    assert cols["force_N"][-1] == pytest.approx(0.0, abs=1e-7 * cols["force_N"].max())
    assert cols["penetration_m"][-1] > 0.0
    assert np.all(np.diff(cols["viscous_loss_J"]) >= -1e-18)
    assert np.max(np.abs(cols["residual_J"])) < 1e-8 * cols["kinetic_J"][0]
    names = write_simulation(result, tmp_path, SCENES / "viscoelastic_talc.toml", plots=False)
    assert "timeseries.csv" in names
    assert "viscous_loss_J" in (tmp_path / "timeseries.csv").read_text().splitlines()[0]


def test_vanishing_dissipative_constant_is_the_elastic_hertz_bounce():
    ratios = []
    for a in (1e-6, 1e-8, 1e-10, 1e-12):
        d = dynamics.simulate_drop(model(dissipative_constant=a, rtol=1e-11), 0.1)
        ratios.append(d.rebound_height / 0.1)
        x2 = float(beta(a)) * d.impact_speed**0.2
        assert 1.0 - ratios[-1] == pytest.approx(2 * ve.C1 * x2, rel=2e-2, abs=2e-10)  # e² ≈ 1 − 2C1x²
    assert ratios[-1] == pytest.approx(1.0, abs=1e-8)
    assert np.all(np.diff(ratios) > 0)
    elastic = dynamics.simulate_drop(model(dissipative_constant=None, rtol=1e-11), 0.1).contact
    tiny = dynamics.simulate_drop(model(dissipative_constant=1e-12, rtol=1e-11), 0.1).contact
    assert tiny.max_penetration == pytest.approx(elastic.max_penetration, rel=1e-7)
    assert tiny.contact_time == pytest.approx(elastic.contact_time, rel=1e-6)


# ---------------------------------------------------------------- with the other effects


def test_with_adhesion_it_sticks_below_a_height_and_rebounds_above_monotonically():
    hs = list(np.geomspace(0.01, 2.0, 24))
    auto = dynamics.simulate_drops([model(adhesion=ADH, rtol=1e-9)] * len(hs), hs)
    stuck = np.array([d.stuck for d in auto])
    reb = np.array([d.rebound_height for d in auto])
    assert stuck[0] and not stuck[-1]
    first = int(np.argmin(stuck))
    assert stuck[:first].all() and not stuck[first:].any()  # one threshold
    assert np.all(np.diff(reb[first:]) > 0)  # h'(h) increases
    # below the talc rebound, which has no adhesion; the two integrators agree
    talc = dynamics.simulate_drops([model(rtol=1e-9)] * len(hs), hs)
    assert np.all(reb < np.array([d.rebound_height for d in talc]))
    ref = [dynamics.simulate_drop(model(adhesion=ADH, rtol=1e-11, method="DOP853"), h) for h in hs[first::4]]
    for d, r in zip(auto[first::4], ref, strict=True):
        assert abs(d.rebound_height - r.rebound_height) / d.drop_height < 1e-7
    for d in auto:
        en = d.contact.energy
        assert abs(en["residual_J"]) < 1e-7 * en["kinetic_in_J"]
        assert en["viscous_loss_J"] > 0.0 and en["bulk_loss_J"] == 0.0
        if not d.stuck:
            assert en["crack_drag_J"] > 0.0


def test_dynamic_critical_height_brackets_the_sticking():
    m = model(adhesion=ADH, rtol=1e-9)
    hc = dynamics.critical_height(m, tolerance=1e-6)
    assert dynamics.simulate_drop(m, hc.low).stuck
    assert not dynamics.simulate_drop(m, hc.high).stuck


@pytest.mark.parametrize("method", ["auto", "DOP853"])
def test_with_gravity_in_contact_the_budget_closes_with_the_weights_work(method):
    for h in (1e-4, 0.05):
        d = dynamics.simulate_drop(model(gravity_in_contact=True, rtol=1e-10, method=method), h)
        en = d.contact.energy
        assert en["gravity_work_J"] > 0.0
        closure = en["kinetic_out_J"] + en["viscous_loss_J"] - en["gravity_work_J"]
        assert en["kinetic_in_J"] == pytest.approx(closure, rel=1e-8)
        delta_end, u_end, _w = _si_reference(d.impact_speed, gravity=G)
        assert d.contact.exit_speed == pytest.approx(-u_end, rel=1e-7)
        assert d.rebound_height == pytest.approx(u_end**2 / (2 * G) - delta_end, rel=1e-7)


def test_air_drag_acts_in_flight_only():
    vt2 = float(effects.terminal_speed_squared(BALL3.mass, BALL3.radius, 1.2, 0.47, G))
    h = 0.5
    d = dynamics.simulate_drop(model(terminal_speed2=vt2, rtol=1e-10), h)
    v_in = float(effects.fall_speed(h, G, vt2))
    e = e_integrated(v_in)
    assert d.impact_speed == pytest.approx(v_in, rel=1e-8)
    assert d.rebound_height == pytest.approx(float(effects.rise_height(e * v_in, G, vt2)), rel=1e-7)


# ---------------------------------------------------------------- the energy-balance fidelity


def test_energy_balance_talc_is_the_pade_restitution_squared():
    s = scene(["viscoelastic_loss"], fidelity="energy-balance")
    d = runner.simulate_scene(s).drops
    v = np.sqrt(2 * G * d.drop_height)
    e2 = np.asarray(ve.restitution_pade(speed=v, beta=beta())) ** 2
    np.testing.assert_allclose(d.rebound_height, e2 * d.drop_height, rtol=1e-13)
    np.testing.assert_allclose(d.energy["viscous_loss_J"], (1 - e2) * BALL3.mass * G * d.drop_height, rtol=1e-12)
    assert np.all(d.energy["bulk_loss_J"] == 0.0)
    # and the dynamics of the same scene within the approximant's 1 %
    dyn = runner.simulate_scene(scene(["viscoelastic_loss"])).drops
    np.testing.assert_allclose(dyn.rebound_height, d.rebound_height, rtol=2e-2)


def test_energy_balance_clean_drops_use_e_squared_for_alpha0_with_a_self_consistent_hc():
    s = scene(
        ["viscoelastic_loss", "adhesion"],
        fidelity="energy-balance",
        indenters=[{"name": "ball3", "surface": "clean", "drop_heights_hc": [0.999, 1.001, 2.0, 10.0]}],
    )
    d = runner.simulate_scene(s).drops
    assert d.stuck.tolist() == [True, False, False, False]
    hc = eb.eq17_critical_height(s, s.runs[0])
    e2 = float(ve.restitution_pade(speed=math.sqrt(2 * G * hc), beta=beta())) ** 2
    plain = eb.critical_heights(
        np.array([BALL3.radius]), np.array([BALL3.mass]), K, np.array([e2]), np.zeros(1), 0.55, 35.15,
        g=G, hertz_constant=s.hertz_constant,
    )  # fmt: skip
    assert hc == pytest.approx(float(plain[0]), rel=1e-12)  # the fixed point h_c = Eq17(α0 = e(v(h_c))²)
    en = d.energy
    closure = en["kinetic_out_J"] + en["viscous_loss_J"] + en["crack_drag_J"] + en["elastic_stored_J"]
    np.testing.assert_allclose(en["kinetic_in_J"], closure, rtol=1e-12)


# ---------------------------------------------------------------- the scene


def test_a_scene_naming_both_bulk_losses_is_refused():
    rubber = {"young_modulus": E, "poisson": NU, "alpha0": 0.625, "dissipative_constant_s": A}
    for where in ("simulation", "indenter"):
        with pytest.raises(InputError) as info:
            if where == "simulation":
                scene(["bulk_loss", "viscoelastic_loss"], rubber=rubber)
            else:
                ind = {"name": "ball3", "surface": "talc", "drop_heights_mm": [10], "effects": [
                    "viscoelastic_loss", "bulk_loss"]}  # fmt: skip
                scene([], rubber=rubber, indenters=[ind])
        msg = str(info.value)
        assert "'bulk_loss'" in msg and "'viscoelastic_loss'" in msg and "\n" not in msg


@pytest.mark.parametrize("value", [None, -5e-5, 0.0, float("nan"), float("inf"), "fast"])
def test_a_missing_or_bad_dissipative_constant_is_refused_by_name(value):
    rubber = {"young_modulus": E, "poisson": NU}
    if value is not None:
        rubber["dissipative_constant_s"] = value
    with pytest.raises(InputError, match=r"\[rubber\] dissipative_constant_s") as info:
        scene(["viscoelastic_loss"], rubber=rubber)
    assert "\n" not in str(info.value)


def test_the_dissipative_constant_is_read_only_for_the_effect():
    s = scene(["bulk_loss"], rubber={"young_modulus": E, "poisson": NU, "alpha0": 0.6, "dissipative_constant_s": -1})
    assert s.rubber.dissipative_constant is None
    assert runner.drop_model(s, s.runs[0]).dissipative_constant is None


def test_the_sample_scene_is_the_paper_like_rate_dependent_talc():
    s = load_scene(SCENES / "viscoelastic_talc.toml")
    assert s.all_effects == {"viscoelastic_loss"} and s.rubber.dissipative_constant == A
    assert {run.indenter.name for run in s.runs} == {"ball3"}
    assert float(e_integrated(2.0)) ** 2 == pytest.approx(0.625, abs=0.005)
    d = runner.simulate_scene(s).drops
    assert len(set(d.drop_height.tolist())) >= 5 and not d.stuck.any()


# ---------------------------------------------------------------- nothing viscoelastic unless named


def test_a_scene_without_the_effect_never_calls_the_viscoelastic_equations(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the viscoelastic equations were touched by a scene without viscoelastic_loss")

    for name in ("contact_force", "beta", "log_beta", "restitution_pade", "integrate_reduced"):
        monkeypatch.setattr(ve, name, boom)
    monkeypatch.setattr(contact, "viscous_hertz_rhs", boom)
    monkeypatch.setattr(contact, "_viscous_contact", boom)
    monkeypatch.setattr(contact, "_viscous_contacts", boom)
    monkeypatch.setattr(contact, "viscous_hertz_end", boom)
    monkeypatch.setattr(contact, "viscous_hertz_end", boom)
    monkeypatch.setattr(eb, "viscoelastic_resilience", boom)
    rubber = {"young_modulus": E, "poisson": NU, "alpha0": 0.625, "dissipative_constant_s": A}
    inds = [
        {"name": "ball3", "surface": "talc", "drop_heights_mm": [10, 100]},
        {"name": "ball3", "surface": "clean", "drop_heights_mm": [50, 200]},
    ]
    for fidelity, method in (("energy-balance", "auto"), ("dynamics", "auto"), ("dynamics", "DOP853")):
        s = scene(["bulk_loss", "adhesion"], rubber=rubber, fidelity=fidelity, indenters=inds, method=method)
        d = runner.simulate_scene(s).drops
        assert "viscous_loss_J" not in d.energy
        assert d.rebound_height[0] / d.drop_height[0] == pytest.approx(0.625, rel=1e-7)


@pytest.mark.parametrize("k, a0", [(1.2e6, 0.625), (3.3e5, 1.0), (7.0, 1e-3)])
def test_bulk_loss_moduli_plain_floats_match_the_array_path(k, a0):
    # The per-drop fast path on plain floats gives the very same floats as the validated path.
    fast = effects.bulk_loss_moduli(k, a0)
    slow = effects.bulk_loss_moduli(np.float64(k).reshape(()), np.array(a0))
    assert fast == slow and all(type(x) is float for x in fast)


@pytest.mark.parametrize(
    "k, a0, name",
    [(-1.0, 0.5, "elastic_constant"), (math.inf, 0.5, "elastic_constant"), (math.nan, 0.5, "elastic_constant"),
     (1e6, 0.0, "alpha0"), (1e6, 1.5, "alpha0"), (1e6, math.nan, "alpha0")],
)  # fmt: skip
def test_bulk_loss_moduli_plain_floats_still_refuse_bad_values(k, a0, name):
    with pytest.raises(DomainError, match=name):
        effects.bulk_loss_moduli(k, a0)
