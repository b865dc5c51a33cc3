"""Hard cases of the joint fit (issue 3): each is handled, reported, and does not crash."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reboundfit.campaign.data import Campaign, CriticalHeights, Drops, ErrorModel
from reboundfit.catalog import CATALOG, Indenter
from reboundfit.diagnostics import ReboundError
from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting import joint
from reboundfit.fitting.joint import fit_joint
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import sample_like_campaign, synthetic_campaign

MATERIAL = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}


def build(rows, critical=()):
    names = {r[0] for r in rows} | {c[0] for c in critical}
    d = Drops(
        np.array([r[0] for r in rows], dtype=object),
        np.array([r[1] for r in rows], dtype=object),
        np.array([r[2] for r in rows], dtype=float),
        np.array([r[3] for r in rows], dtype=float),
        np.arange(1, len(rows) + 1),
        np.full(len(rows), "t.csv", dtype=object),
    )
    c = CriticalHeights(np.array([x[0] for x in critical], dtype=object), np.array([x[1] for x in critical], float))
    return Campaign(d, c, {n: CATALOG[n] for n in names})


def rows_of(c):
    d = c.drops
    return [(d.indenter[i], d.surface[i], d.drop_height[i], d.rebound_height[i]) for i in range(len(d))]


def clean_dict(fit):
    d = fit.to_dict()
    json.dumps(d, allow_nan=False)
    return d


def within(fit, name, true, k=3.5):
    return abs(fit.value(name) - true) < k * fit.stderr(name)


def test_hard_case_bounce_at_or_above_the_talc_line():
    # A heavy indenter (h_c = 0.25 mm) rebounds at 0.99 α0 h at lab heights, so 3 % noise puts many of its rebounds
    # at h' >= α0 h: the master curve's log is undefined there; the joint fit takes no log and keeps them.
    heavy = Indenter("heavy", 0.01, 0.04)
    c = synthetic_campaign(
        PAPER,
        ("ball2", "ball4", heavy),
        talc_indenters=("ball3",),
        seed=2,
        clean_heights={"heavy": np.geomspace(0.05, 1.5, 8)},
    )
    above = (c.drops.surface == "clean") & (c.drops.rebound_height >= PAPER.alpha0 * c.drops.drop_height)
    assert above.sum() >= 2
    fit = fit_joint(c, **MATERIAL)
    d = clean_dict(fit)
    assert d["success"] and any("at or above the talc line" in w["message"] for w in d["warnings"])
    assert all(within(fit, k, v) for k, v in (("alpha0", PAPER.alpha0), ("n", PAPER.n), ("kw", PAPER.kw)))


def test_hard_case_every_drop_of_one_indenter_stuck():
    c = synthetic_campaign(PAPER, ("ball2", "ball3", "ball5"), measured_critical=("ball2", "ball5"), seed=4)
    hc3 = indenter_critical_height(CATALOG["ball3"], PAPER)
    rows = [r for r in rows_of(c) if r[0] != "ball3"]
    rows += [("ball3", "clean", f * hc3, 0.0) for f in (0.3, 0.5, 0.7, 0.85)]
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    fit = fit_joint(build(rows, crit), **MATERIAL)
    d = clean_dict(fit)
    assert d["success"]
    assert any("every clean drop of ball3 stuck" in w["message"] for w in d["warnings"])
    row = next(r for r in d["indenters"] if r["indenter"] == "ball3")
    assert row["n_clean"] == 0 and row["n_stuck"] == 4
    assert row["critical_height_fitted_m"] > 0.85 * hc3  # the censoring holds h_c above its highest stuck drop
    free = d["free_hc"]
    assert "ball3" not in free["critical_heights"]
    assert free["critical_height_lower_bounds_m"]["ball3"] == pytest.approx(0.85 * hc3)


def test_hard_case_single_indenter():
    c = synthetic_campaign(
        PAPER, ("ball3",), talc_indenters=("ball3",), clean_factors=(0.5, 0.8, 1.3, 2, 3, 5, 8), repeats=2, seed=5
    )
    fit = fit_joint(c, **MATERIAL)
    d = clean_dict(fit)
    assert d["success"] and d["fitted"] == ["alpha0", "n", "kw"]  # n from the shape of one rebound curve
    assert within(fit, "alpha0", PAPER.alpha0) and within(fit, "kw", PAPER.kw) and within(fit, "n", PAPER.n)
    assert d["free_hc"]["verdict"].startswith("Only one indenter")
    assert d["free_hc"]["delta_aic"] == pytest.approx(0.0, abs=1e-3)  # the same model reparametrised


def test_hard_case_only_talc_data():
    rows = [
        ("ball3", "talc", h, 0.625 * h * (1 + 0.01 * s))
        for h, s in zip((0.05, 0.1, 0.2, 0.4), (1, -1, 0, 1), strict=True)
    ]
    fit = fit_joint(build(rows), **MATERIAL)
    d = clean_dict(fit)
    assert d["fitted"] == ["alpha0"] and d["success"]
    assert d["parameters"]["alpha0"]["value"] == pytest.approx(0.625, abs=0.01)
    assert d["parameters"]["alpha0"]["stderr"] > 0
    for name in ("n", "kw", "w", "beta", "psi"):
        assert d["parameters"][name]["value"] is None and d["parameters"][name]["stderr"] is None
    assert "clean-surface drops" in d["message"] and "measured critical heights" in d["message"]
    assert d["free_hc"] is None
    assert d["indenters"][0]["critical_height_fitted_m"] is None
    assert fit.parameter_set() is None


def test_hard_case_projectiles_only():
    c = synthetic_campaign(
        PAPER, ("projectile1", "projectile2", "projectile3", "projectile4"), talc_indenters=("projectile2",), seed=6
    )
    fit = fit_joint(c, **MATERIAL)
    assert clean_dict(fit)["success"]
    for name, true in (("alpha0", PAPER.alpha0), ("n", PAPER.n), ("kw", PAPER.kw)):
        assert within(fit, name, true), name


def test_hard_case_duplicate_rows():
    c = synthetic_campaign(PAPER, ("ball2", "ball4"), talc_indenters=("ball3",), seed=8)
    rows = rows_of(c)
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    once = fit_joint(build(rows, crit), intervals="covariance", **MATERIAL)
    twice = fit_joint(build(rows + rows, crit), intervals="covariance", **MATERIAL)
    d = clean_dict(twice)
    # Duplicates are the reader's to report (once, see test_report_documents); the joint fit does not repeat it.
    assert not any("duplicate" in w["message"] for w in d["warnings"])
    assert twice.value("alpha0") == pytest.approx(once.value("alpha0"), abs=3 * once.stderr("alpha0"))
    # the talc block is doubled, so alpha0 narrows by about sqrt(2)
    assert twice.stderr("alpha0") < 0.85 * once.stderr("alpha0")


def test_hard_case_heights_spanning_four_decades():
    heights = np.geomspace(1e-3, 10.0, 13)  # 1 mm to 10 m
    c = synthetic_campaign(
        PAPER,
        ("ball5", "ball6"),
        clean_heights=heights,
        talc_indenters=("ball6",),
        talc_heights=heights,
        max_height=10.0,
        seed=9,
    )
    fit = fit_joint(c, **MATERIAL)
    d = clean_dict(fit)
    assert d["success"] and any("span 4.0 decades" in w["message"] for w in d["warnings"])
    for name, true in (("alpha0", PAPER.alpha0), ("n", PAPER.n), ("kw", PAPER.kw)):
        assert within(fit, name, true), name
    assert 0.5 < d["chi2_red"] < 2.0


def test_hard_case_parameter_at_its_bound():
    # Talc rebounds at 102 % of the drop: alpha0 wants to exceed its bound 1.
    c = synthetic_campaign(PAPER.with_(alpha0=0.999), ("ball2", "ball4"), talc_indenters=(), seed=10)
    rows = rows_of(c) + [("ball3", "talc", h, 1.02 * h) for h in (0.05, 0.1, 0.2, 0.4, 0.8)]
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    fit = fit_joint(build(rows, crit), **MATERIAL)
    d = clean_dict(fit)
    # a value at a bound is not a measurement: null, with the reason (issue 18)
    assert d["parameters"]["alpha0"]["value"] is None and d["parameters"]["alpha0"]["reason"].startswith("at_bound")
    assert d["parameters"]["alpha0"]["stderr"] is None and d["parameters"]["alpha0"]["ci_low"] is None
    assert any("alpha0 is at its bound 1" in w["message"] for w in d["warnings"])
    assert "alpha0" in d["fitted"]
    # the others still get uncertainties, marked as conditional on alpha0 held at its bound (issue 18 case 6)
    assert d["parameters"]["n"]["stderr"] > 0 and d["parameters"]["kw"]["stderr"] > 0
    for name in ("n", "kw", "w", "beta", "psi"):
        assert d["parameters"][name]["conditional_on"] == ["alpha0"], name
    assert d["parameters"]["alpha0"]["conditional_on"] == []
    assert d["correlation"]["names"] == ["n", "kw"]


def test_hard_case_parameter_at_its_bound_in_the_reports():
    from reboundfit.report.json_report import report_dict
    from reboundfit.report.markdown import render_markdown
    from reboundfit.run.fit import run_fit

    c = synthetic_campaign(PAPER.with_(alpha0=0.999), ("ball2", "ball4"), talc_indenters=(), seed=10)
    rows = rows_of(c) + [("ball3", "talc", h, 1.02 * h) for h in (0.05, 0.1, 0.2, 0.4, 0.8)]
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    res = run_fit(build(rows, crit), None, plots=False, files=["at_bound.csv"], **MATERIAL)
    rep = report_dict(res)
    assert rep["alpha0"] is None and rep["null_reasons"]["alpha0"].startswith("at_bound")
    assert rep["n"]["conditional_on"] == ["alpha0"] and rep["kw"]["conditional_on"] == ["alpha0"]
    md = render_markdown(res, rep)
    assert "Conditional on a bound" in md and "hold α0 at its bound" in md


def test_hard_case_fit_that_does_not_converge():
    # One solver iteration and nothing after it: no σ estimation and no reweighting rounds, whose many
    # capped solves would reach the optimum anyway.
    c = sample_like_campaign(seed=11)
    fixed = ErrorModel(sigma_from="observed")
    fit = fit_joint(c, max_nfev=1, errors=fixed, error_model="fixed", **MATERIAL)
    d = clean_dict(fit)
    assert d["success"] is False and "did not converge" in d["message"]
    assert any("did not converge" in w["message"] for w in d["warnings"])
    for name in ("alpha0", "n", "kw"):
        assert d["parameters"][name]["value"] is not None  # the last iterate is reported
        assert d["parameters"][name]["stderr"] is None and d["parameters"][name]["ci_low"] is None
    assert d["correlation"] is None


def test_hard_case_nothing_to_fit_raises():
    with pytest.raises(ReboundError, match="nothing can be fitted"):
        fit_joint(build([("ball3", "clean", 0.05, 0.0), ("ball3", "clean", 0.02, 0.0)]), **MATERIAL)
    with pytest.raises(ReboundError, match="nothing can be fitted"):
        fit_joint(build([]), **MATERIAL)


def test_hard_case_only_measured_critical_heights():
    crit = [(n, indenter_critical_height(CATALOG[n], PAPER)) for n in ("ball1", "ball2", "ball3", "ball4", "ball6")]
    fit = fit_joint(build([], crit), **MATERIAL)
    d = clean_dict(fit)
    assert d["fitted"] == ["n", "kw"] and d["fixed"] == {"alpha0": PAPER.alpha0}
    assert any("alpha0 held" in w["message"] for w in d["warnings"])
    assert d["parameters"]["n"]["value"] == pytest.approx(PAPER.n, abs=1e-6)  # exact data
    assert d["parameters"]["kw"]["value"] == pytest.approx(PAPER.kw, rel=1e-5)


def test_hard_case_single_measured_critical_height_holds_n():
    fit = fit_joint(
        build(
            [("ball3", "talc", 0.1, 0.0625), ("ball3", "talc", 0.3, 0.1875)],
            [("ball3", indenter_critical_height(CATALOG["ball3"], PAPER))],
        ),
        **MATERIAL,
    )
    d = clean_dict(fit)
    assert d["fitted"] == ["alpha0", "kw"] and d["fixed"] == {"n": PAPER.n}
    assert d["parameters"]["kw"]["value"] == pytest.approx(PAPER.kw, rel=1e-4)


def test_hard_case_stuck_talc_drop_is_left_out():
    c = synthetic_campaign(PAPER, ("ball2", "ball4"), talc_indenters=("ball3",), seed=12)
    rows = [*rows_of(c), ("ball3", "talc", 0.3, 0.0)]
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    d = clean_dict(fit_joint(build(rows, crit), **MATERIAL))
    assert any(
        "talc drop(s) with a zero rebound left out" in w["message"] and "t.csv:" in w["message"] for w in d["warnings"]
    )
    assert abs(d["parameters"]["alpha0"]["value"] - PAPER.alpha0) < 0.02


def test_hard_case_singular_covariance_is_guarded(monkeypatch):
    # Force the Gauss-Newton covariance to fail: no stderr, no NaN, intervals from the profile.
    monkeypatch.setattr(joint, "covariance", lambda *a, **k: (None, "the Jacobian is singular (forced)"))
    fit = fit_joint(sample_like_campaign(seed=13), **MATERIAL)
    d = clean_dict(fit)
    assert d["success"] and d["correlation"] is None
    assert any("covariance not available: the Jacobian is singular" in w["message"] for w in d["warnings"])
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        assert d["parameters"][name]["stderr"] is None
    for name in ("alpha0", "n", "kw"):  # the profile still brackets the value
        p = d["parameters"][name]
        assert p["ci_low"] < p["value"] < p["ci_high"]
    assert all(r["critical_height_fitted_stderr_m"] is None for r in d["indenters"])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    names=st.lists(st.sampled_from(sorted(CATALOG)), min_size=1, max_size=3, unique=True),
    factors=st.lists(st.floats(0.2, 30.0), min_size=1, max_size=6),
    talc=st.booleans(),
    crit=st.booleans(),
    seed=st.integers(0, 10_000),
)
def test_any_small_campaign_gives_a_finite_report_or_a_clean_refusal(names, factors, talc, crit, seed):
    c = synthetic_campaign(
        PAPER,
        names,
        clean_factors=factors,
        talc_indenters=names[:1] if talc else (),
        talc_heights=(0.05, 0.2),
        measured_critical=crit,
        max_height=10.0,
        seed=seed,
    )
    try:
        fit = fit_joint(c, **MATERIAL)
    except ReboundError as exc:
        assert "nothing can be fitted" in str(exc)
        return
    d = clean_dict(fit)
    for p in d["parameters"].values():
        for key in ("value", "stderr", "ci_low", "ci_high"):
            assert p[key] is None or math.isfinite(p[key])


def test_hard_case_profile_interval_reaching_a_bound_stops_there():
    # alpha0 = 0.98 from three talc drops (3 % each): its 95 % interval would pass 1, the profile stops at the bound.
    c = synthetic_campaign(PAPER.with_(alpha0=0.98), ("ball2", "ball4"), talc_indenters=(), seed=14)
    rows = [*rows_of(c), *[("ball3", "talc", h, 0.98 * h) for h in (0.1, 0.3, 0.6)]]
    crit = list(zip(c.critical.indenter, c.critical.critical_height, strict=True))
    d = clean_dict(fit_joint(build(rows, crit), **MATERIAL))
    a0 = d["parameters"]["alpha0"]
    assert a0["value"] < 1.0 and a0["stderr"] > 0
    assert a0["ci_high"] == 1.0 and a0["ci_low"] < a0["value"]
    assert any("alpha0: the 95 % interval extends to its upper bound 1" in w["message"] for w in d["warnings"])
