"""Analysis A, the paper's procedure: exact on noise-free data, and every hard case reported, not crashed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from reboundfit.campaign.data import Campaign, CriticalHeights, Drops
from reboundfit.catalog import CATALOG, Indenter
from reboundfit.equations.model import indenter_critical_height, rebound_curve
from reboundfit.fitting.procedure import paper_procedure, similar_balls
from reboundfit.params import PAPER

BALLS = ("ball1", "ball2", "ball3", "ball4", "ball5", "ball6")
PROJECTILES = ("projectile1", "projectile2", "projectile3", "projectile4")


ALL = tuple(CATALOG.values())


def campaign(
    params=PAPER,
    indenters=ALL,
    talc=("ball3", "ball6"),
    critical=True,
    factors=(0.5, 0.8, 1.5, 2, 3, 5, 8, 12, 20),
    talc_heights=(0.02, 0.1, 0.3, 1.0),
):
    """A noise-free campaign from the closed form (Eqs 17 and 22)."""
    talc = [CATALOG[t] if isinstance(t, str) else t for t in talc]
    table = {i.name: i for i in (*indenters, *talc)}
    names, surf, h, hp, cn, chc = [], [], [], [], [], []
    for i in indenters:
        hc = indenter_critical_height(i, params)
        hh = hc * np.asarray(factors, dtype=float)
        names += [i.name] * hh.size
        surf += ["clean"] * hh.size
        h += hh.tolist()
        hp += rebound_curve(i, params, hh).tolist()
        if critical:
            cn.append(i.name)
            chc.append(hc)
    for t in talc:
        names += [t.name] * len(talc_heights)
        surf += ["talc"] * len(talc_heights)
        h += list(talc_heights)
        hp += [params.alpha0 * x for x in talc_heights]
    drops = Drops(
        np.array(names, dtype=object),
        np.array(surf, dtype=object),
        np.array(h),
        np.array(hp),
        np.arange(1, len(h) + 1),
        np.full(len(h), "synthetic.csv", dtype=object),
    )
    return Campaign(drops, CriticalHeights(np.array(cn, dtype=object), np.array(chc, dtype=float)), table)


def similar(diameters_mm, density_const=4.1e3):
    """Exactly similar balls: M = c D³."""
    return tuple(Indenter(f"s{d:g}", d * 1e-3, density_const * (d * 1e-3) ** 3, "ball") for d in diameters_mm)


def test_noise_free_table_i_campaign_reproduces_the_truth():
    r = paper_procedure(campaign())
    assert r.alpha0.value == pytest.approx(PAPER.alpha0, rel=1e-12)
    assert r.n_talc == 8
    for name, (hc, count, kw) in r.kw_by_indenter.items():
        assert count == 1
        assert hc == pytest.approx(indenter_critical_height(CATALOG[name], PAPER), rel=1e-12)
        assert kw == pytest.approx(PAPER.kw, rel=1e-10), name
    assert r.kw.value == pytest.approx(35.15, rel=1e-10)
    assert r.w.value == pytest.approx(35.15 / 1440, rel=1e-10)
    assert r.beta.value == pytest.approx((4 + 3 * 0.55) / 10, abs=1e-12)
    assert r.n_from_beta.value == pytest.approx(0.55, abs=1e-11)
    assert r.master_intercept.value == pytest.approx(PAPER.alpha0, rel=1e-10)
    assert r.n_master_excluded == 0
    for name, hc in r.critical_heights.items():
        assert hc == pytest.approx(indenter_critical_height(CATALOG[name], PAPER), rel=1e-10)


def test_table_i_balls_give_the_papers_psi():
    """Table I's balls are similar only to ~2 %: the regression gives ψ = -2.28, n = 0.54, as the paper found,
    although the data are exact for n = 0.55 (ψ = -2.299)."""
    r = paper_procedure(campaign())
    assert r.psi_indenters == list(BALLS)
    assert set(r.psi_excluded) == set(PROJECTILES)
    assert all("projectile" in why for why in r.psi_excluded.values())
    assert r.psi.value == pytest.approx(-2.28, abs=0.005)
    assert r.n_from_psi.value == pytest.approx(0.54, abs=0.005)
    assert any("projectile1" in n and "ψ" in n for n in r.notes)


@pytest.mark.parametrize("n", [0.3, 0.55, 1.2])
def test_similar_balls_give_psi_and_beta_exactly(n):
    params = PAPER.with_(n=n)
    balls = similar((2, 3, 4, 6, 8, 10))
    r = paper_procedure(campaign(params, balls, talc=balls[:1]), n_assumed=n)
    assert r.psi.value == pytest.approx(-10 / (6 - 3 * n), abs=1e-10)
    assert r.n_from_psi.value == pytest.approx(n, abs=1e-10)
    assert r.beta.value == pytest.approx((4 + 3 * n) / 10, abs=1e-10)
    assert r.n_from_beta.value == pytest.approx(n, abs=1e-10)
    assert r.kw.value == pytest.approx(PAPER.kw, rel=1e-9)
    assert r.psi_excluded == {}


def test_wrong_assumed_n_spreads_kw_across_indenters():
    r = paper_procedure(campaign(), n_assumed=0.7)
    kws = np.array([x[2] for x in r.kw_by_indenter.values()])
    assert kws.std() / kws.mean() > 0.05
    assert r.kw.stderr > 0
    assert r.n_assumed == 0.7
    assert r.beta.value == pytest.approx(0.565, abs=1e-12)  # β does not depend on the assumed n


def test_similarity_detection_keeps_similar_customs_and_names_the_rest():
    inds = {i.name: i for i in similar((2, 5, 9))}
    inds["hollow"] = Indenter("hollow", 6e-3, 0.3e-3)  # a hollow ball: far lighter than D³ says
    inds["nearly"] = Indenter("nearly", 7e-3, 4.1e3 * 7e-3**3 * 1.04)  # within 10 %
    inds["projectile1"] = CATALOG["projectile1"]
    names, excluded = similar_balls(inds, 0.10)
    assert names == ["s2", "s5", "nearly", "s9"]
    assert set(excluded) == {"hollow", "projectile1"}
    assert "not geometrically similar" in excluded["hollow"] and "%" in excluded["hollow"]
    names, excluded = similar_balls(inds, 0.01)
    assert "nearly" in excluded


# ----------------------------------------------------------------------------- hard cases


def test_single_indenter_psi_undefined_and_said_so():
    r = paper_procedure(campaign(indenters=(CATALOG["ball3"],), talc=("ball3",)))
    assert r.psi.value is None and r.n_from_psi.value is None
    assert any("ψ undefined" in n for n in r.notes)
    assert r.kw.value == pytest.approx(35.15, rel=1e-10) and r.kw.stderr is None
    assert r.beta.value == pytest.approx(0.565, abs=1e-12)


def test_projectiles_only():
    r = paper_procedure(campaign(indenters=tuple(CATALOG[n] for n in PROJECTILES), talc=("ball3",)))
    assert r.psi.value is None and r.psi_indenters == []
    assert any("ψ undefined" in n and "projectiles only" in n for n in r.notes)
    assert r.beta.value == pytest.approx(0.565, abs=1e-12)
    assert r.kw.value == pytest.approx(35.15, rel=1e-10)


def test_only_talc_gives_alpha0_and_says_what_else_is_needed():
    r = paper_procedure(campaign(indenters=(), talc=("ball3", "ball6"), critical=False))
    assert r.alpha0.value == pytest.approx(0.625)
    for e in (r.kw, r.w, r.psi, r.beta, r.n_from_beta, r.n_from_psi):
        assert e.value is None
    assert any("no measured critical heights" in n for n in r.notes)
    json.dumps(r.to_dict(), allow_nan=False)


def test_no_talc_leaves_alpha0_kw_beta_undefined_but_psi_defined():
    r = paper_procedure(campaign(talc=()))
    assert r.alpha0.value is None and r.kw.value is None and r.beta.value is None
    assert r.psi.value == pytest.approx(-2.28, abs=0.005)
    assert any("no talc runs" in n for n in r.notes)
    assert any("β undefined" in n for n in r.notes)
    assert r.critical_heights == {}


def test_negative_master_curve_points_are_excluded_and_reported():
    c = campaign()
    d = c.drops
    # Noise at large h: a clean bounce above α0·h, so α0·h − h' < 0 has no logarithm.
    i = int(np.flatnonzero((d.indenter == "ball6") & (d.surface == "clean"))[-1])
    hp = d.rebound_height.copy()
    hp[i] = min(d.drop_height[i], PAPER.alpha0 * d.drop_height[i] * 1.01)
    c2 = Campaign(Drops(d.indenter, d.surface, d.drop_height, hp, d.row, d.source), c.critical, c.indenters)
    r = paper_procedure(c2)
    assert r.n_master_excluded == 1
    assert not r.master.used[r.master.row == d.row[i]].any()
    assert r.beta.value == pytest.approx(0.565, abs=1e-12)  # the rest are exact
    assert any("α0·h − h' <= 0" in n and f"row {d.row[i]}" in n for n in r.notes)
    out = r.to_dict()
    assert out["master_points_excluded"][0]["row"] == int(d.row[i])


def test_every_drop_of_one_indenter_stuck():
    c = campaign(factors=(1.5, 3, 10))
    d = c.drops
    stuck = (d.indenter == "ball1") & (d.surface == "clean")
    hp = np.where(stuck, 0.0, d.rebound_height)
    r = paper_procedure(Campaign(Drops(d.indenter, d.surface, d.drop_height, hp), c.critical, c.indenters))
    assert "ball1" not in set(r.master.indenter)
    assert r.beta.value == pytest.approx(0.565, abs=1e-12)
    assert r.kw_by_indenter["ball1"][2] == pytest.approx(35.15, rel=1e-10)


def test_single_talc_drop_and_two_sizes_have_no_stderr_and_say_so():
    c = campaign(indenters=(CATALOG["ball3"], CATALOG["ball6"]), talc=("ball3",), talc_heights=(0.2,))
    r = paper_procedure(c)
    assert r.alpha0.value == pytest.approx(0.625) and r.alpha0.stderr is None
    assert r.psi.value is not None and r.psi.stderr is None
    assert any("single talc drop" in n for n in r.notes)
    assert any("two points" in n for n in r.notes)


def test_repeated_critical_heights_enter_as_their_geometric_mean():
    c = campaign(indenters=(CATALOG["ball3"], CATALOG["ball5"]))
    hc = c.critical.critical_height
    crit = CriticalHeights(
        np.array(["ball3", "ball3", "ball5"], dtype=object), np.array([hc[0] * 1.1, hc[0] / 1.1, hc[1]])
    )
    r = paper_procedure(Campaign(c.drops, crit, c.indenters))
    assert r.kw_by_indenter["ball3"][0] == pytest.approx(hc[0], rel=1e-12)
    assert r.kw_by_indenter["ball3"][1] == 2


def test_result_is_json_ready_without_nan():
    for c in (campaign(), campaign(talc=()), campaign(indenters=(CATALOG["ball2"],), talc=("ball2",))):
        json.dumps(paper_procedure(c).to_dict(), allow_nan=False)


def test_interval_coverage_on_simulated_campaigns():
    """±2 stderr of β and ⟨k·w⟩ (α0's error propagated) hold the truth in about 95 % of noisy campaigns."""
    from reboundfit.simulation.closed_form import synthetic_campaign

    beta_in, kw_in = [], []
    for seed in range(100):
        r = paper_procedure(synthetic_campaign(seed=seed, repeats=2))
        beta_in.append(abs(r.beta.value - 0.565) < 2 * r.beta.stderr)
        kw_in.append(abs(r.kw.value - 35.15) < 2 * r.kw.stderr)
    assert np.mean(beta_in) >= 0.88
    assert np.mean(kw_in) >= 0.88


def _jitter(c, rel=0.01):
    """The same campaign with rebounds scaled by 1 ± rel alternately (a deterministic scatter)."""
    d = c.drops
    sign = np.where(np.arange(len(d)) % 2 == 0, 1.0, -1.0)
    hp = np.minimum(d.rebound_height * (1 + rel * sign), d.drop_height)
    return Campaign(Drops(d.indenter, d.surface, d.drop_height, hp, d.row, d.source), c.critical, c.indenters)


def test_master_curve_intercept_disagreeing_with_talc_is_flagged():
    consistent = paper_procedure(_jitter(campaign()))
    assert not [n for n in consistent.notes if n.startswith("master curve:")]
    # Clean bounces of a rubber with α0 = 0.55 but talc runs at 0.625: Eq 25's intercept is not the talc α0.
    clean = campaign(params=PAPER.with_(alpha0=0.55), talc=())
    talc = campaign(indenters=(), critical=False)
    both = Campaign(
        Drops(
            *(
                np.concatenate([getattr(clean.drops, f), getattr(talc.drops, f)])
                for f in ("indenter", "surface", "drop_height", "rebound_height", "row", "source")
            )
        ),
        clean.critical,
        {**clean.indenters, **talc.indenters},
    )
    r = paper_procedure(_jitter(both))
    flagged = [n for n in r.notes if n.startswith("master curve:")]
    assert flagged and "talc" in flagged[0]
