"""Known per-point reading errors (``rebound_height_sd_<unit>``, issue 19 item 1): read, combined, recovered.

var_i = σ_model(h'_i)² + sd_i² wherever the rebound variance is formed; the estimated error model is
fitted on top.  The round trips draw rebounds with the known sd only (or the known sd and a σ_rel) and
fit; a few seeds here, the coverage over 200 seeds in ``benchmarks/known_errors.py`` (docs/fit.md: known
sd only, α0 97.5 % and n 98.5 % covered, median χ²_red 0.89; known sd + σ_rel = 5 %, σ_rel within 1.96
stderr in 88.5 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reboundfit.campaign.data import Campaign, Drops
from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import InputError
from reboundfit.fitting.joint import fit_joint
from reboundfit.fitting.likelihood import ml_sigma
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import synthetic_campaign

MATERIAL = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson, "k": PAPER.k}
HEADER = "indenter,surface,drop_height_mm,rebound_height_mm,rebound_height_sd_mm"


def _csv(tmp_path, rows: list[str], header: str = HEADER) -> str:
    path = tmp_path / "drops.csv"
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return str(path)


def test_the_column_is_read_in_si_empty_is_none_and_stuck_is_ignored(tmp_path):
    path = _csv(tmp_path, ["ball3,talc,500,300,1.5", "ball3,talc,250,150,", "ball2,clean,100,0,2"])
    d = read_campaign(path).drops
    assert d.rebound_sd_column == "rebound_height_sd_mm"
    by_h = dict(zip(d.drop_height.round(6), d.rebound_sd, strict=True))
    assert by_h[0.5] == pytest.approx(1.5e-3)
    assert math.isnan(by_h[0.25])
    assert np.all(d.known_variance[d.stuck] == 0)  # stuck (h' = 0): ignored
    assert d.known_variance[d.drop_height == 0.5][0] == pytest.approx(1.5e-3**2)


def test_another_length_unit_is_converted(tmp_path):
    header = HEADER.replace("rebound_height_sd_mm", "rebound_height_sd_cm")
    d = read_campaign(_csv(tmp_path, ["ball3,talc,500,300,0.2"], header)).drops
    assert d.rebound_sd[0] == pytest.approx(2e-3)


@pytest.mark.parametrize("cell", ["-1", "nan", "inf", "abc"])
def test_a_bad_sd_is_refused_naming_file_row_and_column(tmp_path, cell):
    path = _csv(tmp_path, ["ball3,talc,500,300,1", f"ball3,talc,250,150,{cell}"])
    with pytest.raises(InputError) as exc:
        read_campaign(path)
    msg = str(exc.value)
    assert "drops.csv" in msg and "row 2" in msg and "rebound_height_sd_mm" in msg


def test_a_dataframe_given_to_fit_carries_the_column():
    pd = pytest.importorskip("pandas")
    import reboundfit

    c, sd = with_known_sd(0)
    d = c.drops
    df = pd.DataFrame(
        {"indenter": d.indenter, "surface": d.surface, "drop_height_mm": d.drop_height * 1e3}
        | {"rebound_height_mm": d.rebound_height * 1e3, "rebound_height_sd_mm": sd * 1e3}
    )
    df.loc[0, "rebound_height_sd_mm"] = None  # an empty cell: no known error for that row
    res = reboundfit.fit(df)
    ke = res.joint.error_model["known_errors"]
    assert ke["column"] == "rebound_height_sd_mm"
    bounced = d.rebound_height > 0
    assert ke["rows"] == int(bounced.sum()) - int(bounced[0])
    assert ke["median_m"] == pytest.approx(float(np.median(sd[bounced][1:] if bounced[0] else sd[bounced])))


def test_ml_sigma_adds_the_known_variance():
    rng = np.random.default_rng(1)
    m = np.full(4000, 0.1)
    known = np.full(4000, 2e-3**2)
    e = rng.normal(0.0, math.sqrt(1e-3**2 + known[0]), 4000)
    la, _ = ml_sigma(e, m, (math.log(1e-3), math.log(1e-6)), (False, True), known=known)
    assert math.exp(la) == pytest.approx(1e-3, rel=0.15)  # the model's share, not the total 2.2 mm
    la0, _ = ml_sigma(e, m, (math.log(1e-3), math.log(1e-6)), (False, True))
    assert math.exp(la0) == pytest.approx(math.sqrt(5) * 1e-3, rel=0.05)


def with_known_sd(seed: int, sigma_rel: float = 0.0) -> tuple[Campaign, np.ndarray]:
    """A campaign whose rebounds carry a known sd each (0.3-3 mm), plus a relative σ if given; exact otherwise."""
    from reboundfit.campaign.data import ErrorModel

    exact = ErrorModel(rebound_abs=1e-12, rebound_rel=1e-12)
    c = synthetic_campaign(
        PAPER,
        ("ball2", "ball4", "projectile1"),
        talc_indenters=("ball3",),
        talc_heights=(0.03, 0.06, 0.12, 0.25, 0.5, 1.0),
        clean_factors=(0.6, 0.9, 1.5, 2.5, 4.0, 7.0, 12.0),
        measured_critical=True,
        errors=exact,
        seed=seed,
    )
    d = c.drops
    rng = np.random.default_rng(10_000 + seed)
    sd = rng.uniform(0.3e-3, 3e-3, len(d))
    y, h = d.rebound_height, d.drop_height
    total = np.sqrt(sd**2 + (sigma_rel * y) ** 2)
    z = np.where(y > 0, y + total * rng.standard_normal(len(y)), 0.0)
    for _ in range(100):  # redraw what the noise pushed out of (0, h): a bounce stays a bounce
        bad = (y > 0) & ((z <= 0) | (z >= h))
        if not bad.any():
            break
        z[bad] = y[bad] + total[bad] * rng.standard_normal(int(bad.sum()))
    new = Drops(d.indenter, d.surface, h, z, d.row, d.source, sd, "sd_mm")
    return Campaign(new, c.critical, c.indenters), sd


def test_known_sd_only_chi2_near_one_sigma_at_floor_truth_covered():
    hits = dict.fromkeys(("alpha0", "n"), 0)
    seeds = range(4)
    for seed in seeds:
        c, _ = with_known_sd(seed)
        fit = fit_joint(c, intervals="covariance", compare_free_hc=False, **MATERIAL)
        assert fit.success
        dof = fit.chi2 / fit.chi2_red  # the dof the fit divides by
        assert abs(fit.chi2_red - 1.0) < 3.0 * math.sqrt(2.0 / dof)  # within 3 sd of its sampling spread
        em = fit.error_model
        # the model σ collapses beside the known errors: well below the known sd (0.3-3 mm, median 1.65 mm)
        assert math.hypot(em["sigma_abs_m"]["value"], em["sigma_rel"]["value"] * 0.05) < 0.6e-3
        assert em["known_errors"]["column"] == "sd_mm"
        assert em["known_errors"]["rows"] == int(np.sum(c.drops.rebound_height > 0))
        for name in hits:
            p = fit.parameters[name]
            hits[name] += p.ci_low <= getattr(PAPER, name) <= p.ci_high
    assert all(h >= len(seeds) - 1 for h in hits.values()), hits  # 97.5 % and 98.5 % over 200 seeds


def test_known_sd_and_estimated_sigma_rel_recovers_sigma_rel():
    hits = 0
    for seed in range(4):
        c, _ = with_known_sd(seed, sigma_rel=0.05)
        fit = fit_joint(c, intervals="covariance", compare_free_hc=False, **MATERIAL)
        rel = fit.error_model["sigma_rel"]
        assert rel["stderr"] is not None
        hits += abs(rel["value"] - 0.05) <= 2.0 * rel["stderr"]
    assert hits >= 3


def test_without_the_column_the_variance_is_unchanged():
    c = synthetic_campaign(PAPER, ("ball2", "ball4"), talc_indenters=("ball3",), seed=3)
    d = c.drops
    zero = Drops(d.indenter, d.surface, d.drop_height, d.rebound_height, d.row, d.source)
    assert zero.rebound_sd_column == "" and np.all(np.isnan(zero.rebound_sd))
    f1 = fit_joint(c, intervals="covariance", compare_free_hc=False, **MATERIAL)
    assert f1.error_model["known_errors"] is None
    # an all-empty column (header given, no values): the same σ² and numbers, the column named
    named = Campaign(
        Drops(d.indenter, d.surface, d.drop_height, d.rebound_height, d.row, d.source, np.full(len(d), np.nan), "x"),
        c.critical,
        c.indenters,
    )
    f2 = fit_joint(named, intervals="covariance", compare_free_hc=False, **MATERIAL)
    assert f2.value("n") == f1.value("n") and f2.value("alpha0") == f1.value("alpha0")
    assert f2.error_model["known_errors"] == {"column": "x", "rows": 0, "median_m": None}


def test_report_md_says_how_the_two_combine():
    from reboundfit.report.markdown import error_model_text

    em = {"kind": "estimated", "sigma_abs_m": {"value": 1e-6, "stderr": None, "fitted": True}}
    em |= {"sigma_rel": {"value": 1e-4, "stderr": None, "fitted": True}, "n_rebounds": 30}
    em |= {"known_errors": {"column": "rebound_height_sd_mm", "rows": 28, "median_m": 1.2e-3}}
    text = error_model_text(em)
    assert "σ² = σ_model² + sd², with sd from column rebound_height_sd_mm for 28 rows" in text
    assert "median 1.2 mm" in text
    assert "sd from column" not in error_model_text(em | {"known_errors": None})


def test_bulk_loss_fit_adds_the_known_variance():
    from reboundfit.fitting.variants import fit_bulk_loss

    rng = np.random.default_rng(5)
    h = np.repeat(np.geomspace(0.03, 1.0, 8), 4)
    sd = rng.uniform(0.3e-3, 3e-3, h.size)
    y = PAPER.alpha0 * h + sd * rng.standard_normal(h.size)
    args = (h, y, 2e-3, 0.262e-3)
    kw = {"young_modulus": PAPER.young_modulus, "poisson": PAPER.poisson}
    with_sd = fit_bulk_loss(*args, **kw, reading_sd=sd)
    without = fit_bulk_loss(*args, **kw)
    c = with_sd.constant
    assert abs(c.value - PAPER.alpha0) <= 3 * c.stderr
    # the known sd explain the scatter: the model σ at its floors (without them, σ_abs takes ~1.7 mm)
    assert c.sigma_abs_at_floor and c.sigma_rel_at_floor
    assert without.constant.sigma_abs > 1e-3
    assert "+ sd^2 (known, 32 drops)" in with_sd.to_dict()["error_model"]
    assert "sd^2" not in without.to_dict()["error_model"]


def test_problem_variances_carry_the_known_part_through_subset_and_reweighting():
    from reboundfit.campaign.data import ErrorModel
    from reboundfit.fitting.likelihood import build_problem

    c, sd = with_known_sd(2)
    err = ErrorModel(rebound_abs=1e-3, rebound_rel=0.02)
    prob = build_problem(c, 1e6, err)
    nt = len(prob.talc_h)
    rows = prob.obs_src[: nt + len(prob.bounce_h)]
    y = c.drops.rebound_height[rows]
    expect = err.rebound_sigma(y) ** 2 + sd[rows] ** 2
    np.testing.assert_allclose(np.concatenate([prob.talc_sig, prob.bounce_sig]) ** 2, expect, rtol=1e-12)
    sub = prob.subset(np.arange(0, nt, 2), np.arange(1, len(prob.bounce_h), 2), np.arange(0))
    np.testing.assert_array_equal(sub.talc_known, sd[rows[:nt][::2]] ** 2)
    theta = np.array([PAPER.alpha0, PAPER.n, math.log(PAPER.kw)])
    talc, _ = sub.model_rebounds(theta)
    rw = sub.reweighted(theta, err)
    np.testing.assert_allclose(rw.talc_sig**2, err.rebound_sigma(talc) ** 2 + sub.talc_known, rtol=1e-12)


def test_too_few_rebounds_say_the_assumed_sigma_adds_to_the_known_sd():
    from reboundfit.campaign.data import CriticalHeights

    c, _ = with_known_sd(0)
    talc = Campaign(c.drops.select(c.drops.surface == "talc"), CriticalHeights([], []), c.indenters)
    fit = fit_joint(talc, intervals="covariance", compare_free_hc=False, **MATERIAL)
    msgs = [w.message for w in fit.warnings if w.code == "underdetermined" and "error model" in w.message]
    assert len(msgs) == 1 and msgs[0].endswith("(on top of the known reading errors)")
