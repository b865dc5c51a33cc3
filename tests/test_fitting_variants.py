"""--bulk-loss viscoelastic and --model dynamics: round trips, report shape, default unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reboundfit import catalog
from reboundfit.campaign.data import Campaign, CriticalHeights, Drops, ErrorModel
from reboundfit.fitting.variants import fit_bulk_loss, talc_alpha0
from reboundfit.params import PAPER
from reboundfit.simulation import dynamics

E, NU = PAPER.young_modulus, PAPER.poisson
ES = E / (1 - NU**2)


def _talc(indenters, heights, repeats, make_hp, seed):
    rng = np.random.default_rng(seed)
    inds = [catalog.CATALOG[n] for n in indenters]
    h = np.tile(np.repeat(np.asarray(heights, float), repeats), len(inds))
    per = len(heights) * repeats
    r = np.repeat([i.radius for i in inds], per)
    m = np.repeat([i.mass for i in inds], per)
    names = np.repeat(np.asarray(indenters, dtype=object), per)
    hp = make_hp(h, r, m)
    err = ErrorModel()
    sig = err.rebound_sigma(hp, talc=True)
    return h, np.maximum(hp + sig * rng.standard_normal(h.size), 1e-6), r, m, names


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bulk_loss_round_trip_recovers_a_within_its_interval(seed):
    a_true = 5.2e-5  # e(2 m/s)² = 0.625 for ball 3
    h, hp, r, m, names = _talc(
        ("ball1", "ball3", "ball6"),
        np.geomspace(0.02, 1.0, 6),
        3,
        lambda h, r, m: talc_alpha0(h, a_true, r, m, ES) * h,
        seed,
    )
    fit = fit_bulk_loss(h, hp, r, m, young_modulus=E, poisson=NU, indenter=names)
    v = fit.viscoelastic
    assert v.ci_low < a_true < v.ci_high
    assert v.stderr > 0 and v.ci_low < v.value < v.ci_high
    assert fit.delta_aic < -10  # the data were viscoelastic: the constant α0 is rejected
    # α0(h) falls with h for every indenter, and rows exist for each (indenter, height)
    assert len(fit.heights) == 3 * 6
    for name in ("ball1", "ball3", "ball6"):
        a = [x["alpha0_viscoelastic"] for x in fit.heights if x["indenter"] == name]
        assert all(np.diff(a) < 0)


def test_constant_alpha0_campaign_is_not_rejected_in_favour_of_viscoelastic():
    h, hp, r, m, names = _talc(("ball3", "ball6"), np.geomspace(0.02, 1.0, 8), 2, lambda h, r, m: 0.625 * h, 7)
    fit = fit_bulk_loss(h, hp, r, m, young_modulus=E, poisson=NU, indenter=names)
    assert fit.delta_aic > -2
    assert abs(fit.constant.value - 0.625) < 3 * fit.constant.stderr
    d = fit.to_dict()
    assert {"dissipative_constant", "constant_alpha0", "delta_aic", "delta_bic", "alpha0_by_height"} <= set(d)
    assert d["dissipative_constant"]["unit"] == "s"


def test_bulk_loss_refuses_one_height():
    from reboundfit.diagnostics import DomainError

    with pytest.raises(DomainError, match="drop_height"):
        fit_bulk_loss([0.1, 0.1, 0.1], [0.06, 0.06, 0.06], 1e-3, 1e-4, young_modulus=E, poisson=NU)


def test_fit_report_bulk_loss_section_and_default_unchanged(tmp_path):
    from reboundfit.run.fit import run_fit
    from reboundfit.simulation.closed_form import sample_like_campaign

    camp = sample_like_campaign()
    plain = run_fit(camp, out=None, plots=False)
    with_bl = run_fit(camp, out=tmp_path / "r", bulk_loss="viscoelastic")
    a, b = plain.to_dict(), with_bl.to_dict()
    assert "bulk_loss" not in a and "dynamics_fit" not in a
    for name in ("alpha0", "n", "kw"):
        assert a[name]["value"] == b[name]["value"]  # the closed-form numbers do not move
    bl = b["bulk_loss"]
    assert bl["dissipative_constant"]["value"] > 0 and math.isfinite(bl["delta_aic"])
    assert (
        "not put into Eq 22" in bl["clean_surface_alpha0"]
        or "alpha0(h) is not put into Eq 22" in bl["clean_surface_alpha0"]
    )
    md = (tmp_path / "r" / "report.md").read_text()
    assert "## Models side by side" in md and "bulk_loss_talc" in md
    assert (tmp_path / "r" / "figures" / "bulk_loss_talc.png").stat().st_size > 0
    from reboundfit.report.terminal import format_summary

    assert "bulk loss: viscoelastic A =" in format_summary(with_bl)
    assert "bulk loss" not in format_summary(plain)


def test_bad_choice_is_one_line_error(monkeypatch, capsys):
    import sys

    from reboundfit.cli.app import main

    monkeypatch.setattr(sys, "argv", ["rebound", "fit", "x.csv", "--bulk-loss", "rate"])
    with pytest.raises(SystemExit) as exc:
        main()
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1, err
    assert "'--bulk-loss': 'rate' is not one of 'constant', 'viscoelastic'" in err[0]


# ------------------------------------------------------------------ --model dynamics


def _dynamics_campaign(params, names, factors, talc_heights, noise, seed):
    rng = np.random.default_rng(seed)
    inds = {n: catalog.CATALOG[n] for n in names}

    def model(ind, adhesive):
        return dynamics.DropModel(
            mass=ind.mass,
            radius=ind.radius,
            elastic_constant=params.elastic_constant,
            alpha0=params.alpha0,
            adhesion=(params.w, params.k, params.n) if adhesive else None,
            rtol=1e-8,
        )

    hcs = [s.critical_height for s in dynamics.critical_heights([model(inds[n], True) for n in names], 1e-8)]
    rows = [(n, "clean", f * hc) for n, hc in zip(names, hcs, strict=True) for f in factors]
    rows += [(n, "talc", h) for n in names[:1] for h in talc_heights]
    drops = dynamics.simulate_drops([model(inds[n], s == "clean") for n, s, _ in rows], [h for *_, h in rows])
    hp = np.array([d.rebound_height for d in drops])
    sig = ErrorModel().rebound_sigma(hp)
    hp = np.where(hp > 0, np.maximum(hp + noise * sig * rng.standard_normal(hp.size), 1e-6), 0.0)
    nd = len(rows)
    d = Drops(
        np.array([r[0] for r in rows], dtype=object),
        np.array([r[1] for r in rows], dtype=object),
        np.array([r[2] for r in rows]),
        hp,
        np.arange(1, nd + 1),
        np.full(nd, "synthetic", dtype=object),
    )
    crit = CriticalHeights(np.array([], dtype=object), np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=object))
    return Campaign(d, crit, inds), dict(zip(names, hcs, strict=True))


@pytest.mark.slow
def test_dynamics_round_trip_recovers_parameters_within_their_errors():
    from reboundfit.fitting.variants import fit_dynamics

    camp, hcs = _dynamics_campaign(PAPER, ("ball2", "ball5"), (0.8, 0.95, 1.1, 1.4, 2.0, 3.5), (0.05, 0.2, 0.8), 0.3, 4)
    assert any(camp.drops.rebound_height == 0)  # censored stuck drops are in the data
    fit = fit_dynamics(camp, young_modulus=E, poisson=NU, k=PAPER.k, start={"alpha0": 0.6, "n": 0.6, "kw": 33.0})
    for name, true in (("alpha0", PAPER.alpha0), ("n", PAPER.n), ("kw", PAPER.kw)):
        assert abs(fit.values[name] - true) < 3 * fit.stderr[name], (name, fit.values[name], fit.stderr[name])
    for n, hc in hcs.items():
        assert fit.critical_heights[n] == pytest.approx(hc, rel=0.05)
    assert fit.aic < fit.closed_form_aic  # the dynamics describe dynamics data better than Eqs 17/22
    d = fit.to_dict()
    assert set(d["parameters"]) == {"alpha0", "n", "kw"} and d["evaluations"] > 3


def test_dynamics_section_in_report_json_and_markdown(tmp_path):
    from reboundfit.fitting.variants import DynamicFit
    from reboundfit.report.markdown import render_markdown
    from reboundfit.run.fit import run_fit
    from reboundfit.simulation.closed_form import sample_like_campaign

    result = run_fit(sample_like_campaign(), out=None, plots=False)
    rows = [{"block": "clean", "indenter": "ball3", "drop_height_m": 0.2, "residual": 0.5}]
    result.dynamics = DynamicFit(
        values={"alpha0": 0.62, "n": 0.55, "kw": 35.0},
        stderr={"alpha0": 0.01, "n": 0.02, "kw": 0.5},
        chi2=10.0,
        aic=16.0,
        bic=20.0,
        closed_form_chi2=12.0,
        closed_form_aic=18.0,
        closed_form_bic=22.0,
        ndata=50,
        critical_heights={"ball3": 0.054},
        closed_form_critical_heights={"ball3": 0.084},
        residuals=rows,
        closed_form_residuals=rows,
        evaluations=7,
        seconds=1.5,
    )
    d = result.to_dict()["dynamics_fit"]
    assert d["delta_aic"] == pytest.approx(-2.0)
    assert d["parameters"]["kw"] == {"value": 35.0, "stderr": 0.5, "unit": "J m^-(2+n) s^n"}
    assert "bulk_loss_convention" in d
    md = render_markdown(result)
    assert "Time-resolved dynamics (--model dynamics)" in md and "| dynamics | 0.62" in md
    from reboundfit.report.figures import draw_all, model_figure_names
    from reboundfit.report.terminal import format_summary

    assert "dynamics fit: α0 = 0.62" in format_summary(result)
    assert model_figure_names(result) == ["dynamics_residuals"]
    figs, notes = draw_all(result, ["dynamics_residuals"])
    assert "dynamics_residuals" in figs and not notes
