"""``rebound plan --temperatures-c``: the planned temperature series (issue 23 item 4)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import ReboundError
from reboundfit.equations.viscoelastic import ZERO_CELSIUS, log10_shift
from reboundfit.fitting.likelihood import ErrorModel
from reboundfit.fitting.temperature import fit_temperature_series
from reboundfit.params import PAPER
from reboundfit.plan import PlanRequest
from reboundfit.plan import information as L
from reboundfit.plan.design import SERIES_MIN_TALC, plan_temperature_series
from reboundfit.plan.information import series_gradient

BALLS = tuple(CATALOG[n] for n in ("ball2", "ball4", "ball6"))
NOISE = ErrorModel(rebound_abs=1e-3, rebound_rel=0.03)
T_REF = 25.0 + ZERO_CELSIUS
T_G = -68.0 + ZERO_CELSIUS


def kelvin(*temps_c: float) -> list[float]:
    return [t + ZERO_CELSIUS for t in temps_c]


def request(drops: int, **changes) -> PlanRequest:
    base = PlanRequest(PAPER, BALLS, drops, 0.01, 1.0, NOISE, robust=False, grid_points=41)
    return replace(base, **changes)


def test_series_gradient_is_the_derivative_of_theta():
    temps = np.array(kelvin(10, 20, 40))
    phi = np.array([0.6, 0.62, 0.64, 0.55, np.log(35.0), 6.2, 140.0])

    def theta(p):
        lg = log10_shift(temps, T_REF, p[5], p[6])
        return np.stack([p[:3], np.full(3, p[3]), p[4] + p[3] * np.log(10) * lg], axis=1)

    g = series_gradient(temps, T_REF, phi[3], phi[5], phi[6])
    for j in range(len(phi)):
        e = np.zeros(len(phi))
        e[j] = 1e-6 * max(1.0, abs(phi[j]))
        fd = (theta(phi + e) - theta(phi - e)) / (2 * e[j])
        np.testing.assert_allclose(g[:, :, j], fd, rtol=1e-6, atol=1e-9)


def test_stderr_of_n_falls_as_temperatures_are_added():
    # The same budget at each temperature (30 drops), the WLF constants held at T_g = -68 °C.
    se = [
        plan_temperature_series(request(30 * len(t)), kelvin(*t), t_ref=T_REF, t_g=T_G).predicted["n"]
        for t in ((10, 20), (10, 20, 30), (10, 20, 30, 40))
    ]
    assert se[0] > se[1] > se[2] > 0


def test_fitted_wlf_needs_four_temperatures_and_is_reported():
    with pytest.raises(ReboundError, match="3 temperatures cannot fit 2 WLF constant"):
        plan_temperature_series(request(60), kelvin(10, 20, 30), t_ref=T_REF)
    sp = plan_temperature_series(request(80), kelvin(10, 20, 30, 40), t_ref=T_REF)
    assert sp.fitted_c == (True, True) and sp.predicted["c1"] > 0 and sp.predicted["c2"] > 0
    held = plan_temperature_series(request(80), kelvin(10, 20, 30, 40), t_ref=T_REF, t_g=T_G)
    assert held.predicted["c1"] is None and held.reasons["c1"].startswith("held")
    assert held.predicted["n"] < sp.predicted["n"]  # fitting C1, C2 costs precision on n
    for d in sp.designs:
        assert len(d) == 20 and np.sum(d.surface == "talc") >= SERIES_MIN_TALC


def test_budget_too_small_and_repeated_temperature_are_refused():
    with pytest.raises(ReboundError, match="at least 5 each"):
        plan_temperature_series(request(12), kelvin(10, 20, 30), t_ref=T_REF, t_g=T_G)
    with pytest.raises(ReboundError, match="given twice"):
        plan_temperature_series(request(60), kelvin(10, 10, 30), t_ref=T_REF, t_g=T_G)


def test_predicted_stderr_of_n_against_simulated_series():
    # Loose: three simulated series of the plan, fitted by the series fit; the scatter of n and its mean
    # error against the truth stay within a few predicted standard errors (a wrong chain rule fails this).
    sp = plan_temperature_series(request(80), kelvin(10, 40), t_ref=T_REF, t_g=T_G)
    est = []
    for s in range(3):
        camps = []
        for i, (t, r, d) in enumerate(zip(sp.temperatures, sp.requests, sp.designs, strict=True)):
            reb = np.zeros(len(d))
            for j in np.unique(d.which):
                for k, surf in enumerate(("clean", "talc")):
                    sel = (d.which == j) & (d.surface == surf)
                    if sel.any():
                        seed = 1000 * s + 100 * i + 10 * int(j) + k
                        reb[sel] = L.simulate_drops(r.params, r.indenters[j], surf, d.height[sel], r.errors, seed)
            names = [r.indenters[j].name for j in d.which]
            camps.append((t, L.campaign_of({b.name: b for b in BALLS}, names, d.surface, d.height, reb)))
        fit = fit_temperature_series(camps, t_ref=T_REF, t_g=T_G)
        est.append(fit.parameters["n"].value)
    se = sp.predicted["n"]
    assert abs(np.mean(est) - PAPER.n) < 4 * se
    assert np.std(est, ddof=1) < 3.5 * se


def rebound(*args: str):
    from typer.testing import CliRunner

    from reboundfit.cli.app import register_commands

    return CliRunner().invoke(register_commands(), list(args))


BASE = ["plan", "--indenters", "ball2,ball4,ball6", "--grid-points", "31", "--local"]


def test_cli_json_with_check():
    r = rebound(*BASE, "--temperatures-c", "10,30", "--wlf-tg-c", "-68", "--t-ref-c", "25", "--drops", "40", "--json",
                "--check", "2")  # fmt: skip
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert obj["temperatures_c"] == [10.0, 30.0] and obj["t_ref_c"] == 25.0
    assert obj["predicted_stderr"]["n"] > 0 and obj["predicted_stderr"]["c1"] is None
    assert obj["reasons"]["c1"].startswith("held") and len(obj["per_temperature"][0]["drops"]) == 20
    chk = obj["check"]
    assert chk["campaigns"] == 2 and chk["converged"] == 2 and chk["empirical_stderr"]["n"] > 0
    assert chk["empirical_stderr"]["c1"] is None  # held: no scatter to report


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--temperatures-c", "10,20,30", "--drops", "60"], "3 temperatures cannot fit 2 WLF"),
        (["--temperatures-c", "10,x", "--drops", "60"], "--temperatures-c: not a temperature"),
        (["--temperatures-c", "10,20", "--wlf-tg-c", "-68", "--drops", "40", "--out", "p"], "not available"),
        (["--wlf-c1", "8", "--drops", "40"], "--wlf-c1 needs --temperatures-c"),
        (["--temperatures-c", "10,20", "--wlf-tg-c", "-68", "--drops", "40", "--guess", "m=0.05"], "constant α0"),
        (["--temperatures-c", "10,20", "--wlf-tg-c", "-68", "--drops", "40", "--jobs", "2"], "--jobs is not"),
    ],
)
def test_cli_bad_input_one_line_exit_2(extra, words):
    r = rebound(*BASE, *extra)
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.output
    assert words in lines[0]


# --- choosing the temperatures (issue 23 item 4: --temperature-range-c, --n-temperatures) ---


def test_chosen_temperatures_are_the_best_subset_and_beat_even_spacing():
    # Five candidates, three chosen, WLF held, the criterion var(n): the exchange's choice must be the best of all
    # 10 subsets as plan_temperature_series itself predicts them (a brute force that does not use the chooser),
    # and no worse than the evenly spaced 0, 20, 40 °C (here strictly better).
    from itertools import combinations

    from reboundfit.plan.design import Criterion, choose_temperatures

    cands = kelvin(0, 10, 20, 30, 40)
    req = request(60)
    sp = choose_temperatures(req, cands, 3, t_ref=T_REF, t_g=T_G, criterion=Criterion())
    brute = {
        c: plan_temperature_series(req, list(c), t_ref=T_REF, t_g=T_G).predicted["n"] for c in combinations(cands, 3)
    }
    best = min(brute, key=lambda c: brute[c])
    assert sp.temperatures == pytest.approx(list(best))
    assert sp.predicted["n"] == pytest.approx(brute[best], rel=1e-9)
    even = plan_temperature_series(req, kelvin(0, 20, 40), t_ref=T_REF, t_g=T_G).predicted["n"]
    ch = sp.choice
    assert ch["evenly_spaced_c"] == pytest.approx([0.0, 20.0, 40.0]) and ch["before"]["n"] == pytest.approx(even)
    assert sp.predicted["n"] < even and ch["after"]["n"] == sp.predicted["n"]


def test_d_optimal_choice_with_fitted_wlf_beats_even_spacing_on_every_parameter():
    from reboundfit.plan.design import candidate_temperatures, choose_temperatures

    cands, notes = candidate_temperatures(kelvin(*range(-20, 41, 4)), None)
    sp = choose_temperatures(request(80), cands, 4, notes=notes)
    ch = sp.choice
    assert (
        ch["criterion"].startswith("D-optimal")
        and ch["criterion_value"]["chosen"] <= ch["criterion_value"]["evenly_spaced"]
    )
    for nm in ("n", "kw_ref", "c1", "c2"):  # every predicted σ falls (first-order: simulated, only n's gain held)
        assert ch["after"][nm] < ch["before"][nm]
    assert len(ch["notes"]) == 2 and "clipped to -20 to 32 °C" in ch["notes"][0]  # WLF: T_g = -68 °C + 100 K
    assert ch["notes"][1].startswith("C1, C2 fitted: their predicted σ")


def test_candidates_outside_the_wlf_range_and_too_few_temperatures_are_refused():
    from reboundfit.plan.design import candidate_temperatures, choose_temperatures

    with pytest.raises(ReboundError, match="outside the range where the WLF shift holds, -68 to 32 °C"):
        candidate_temperatures(kelvin(40, 50, 60), None)
    with pytest.raises(ReboundError, match="outside the range where the WLF shift holds, -30 to 70 °C"):
        candidate_temperatures(kelvin(-50, -40), -30 + ZERO_CELSIUS)
    with pytest.raises(ReboundError, match="needs at least 4 temperatures"):
        choose_temperatures(request(80), kelvin(0, 10, 20, 30), 3)
    with pytest.raises(ReboundError, match="more than the 3 candidate"):
        choose_temperatures(request(80), kelvin(0, 10, 20), 4, t_g=T_G)


def test_cli_chosen_series_json_keys():
    r = rebound(*BASE, "--temperature-range-c", "-80:30", "--temperature-step-c", "5", "--n-temperatures", "3",
                "--wlf-tg-c", "-68", "--t-ref-c", "0", "--drops", "60", "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    ch = obj["choice"]
    assert set(ch) >= {"candidates_c", "chosen_c", "evenly_spaced_c", "criterion", "before", "after", "notes"}
    assert ch["candidates_c"][0] == pytest.approx(-65.0) and ch["candidates_c"][-1] == pytest.approx(30.0)
    assert "clipped" in ch["notes"][0] and obj["temperatures_c"] == pytest.approx(ch["chosen_c"])
    assert ch["after"]["n"] == obj["predicted_stderr"]["n"] and ch["before"]["c1"] is None
    text = rebound(*BASE, "--temperatures-c", "0,10,20,30", "--n-temperatures", "2", "--wlf-tg-c", "-68",
                   "--drops", "40")  # fmt: skip
    assert text.exit_code == 0, text.output
    assert "Chosen: 2 of 4 candidate temperatures" in text.output and "evenly spaced → chosen" in text.output


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--temperature-range-c", "10:40", "--n-temperatures", "3", "--drops", "60"], "needs at least 4 temperatures"),
        (
            ["--temperature-range-c", "40:90", "--n-temperatures", "3", "--drops", "60"],
            "outside the range where the WLF",
        ),
        (["--temperature-range-c", "10:40", "--drops", "60"], "needs --n-temperatures"),
        (["--temperature-range-c", "10-40", "--n-temperatures", "4", "--drops", "80"], "must be LO:HI"),
        (["--temperature-range-c", "40:10", "--n-temperatures", "4", "--drops", "80"], "LO must be below HI"),
        (["--n-temperatures", "4", "--drops", "80"], "--n-temperatures needs --temperatures-c or"),
        (
            ["--temperature-range-c", "0:30", "--temperatures-c", "0,30", "--n-temperatures", "2", "--drops", "80"],
            "not both",
        ),
        (
            ["--temperature-range-c", "0:30", "--n-temperatures", "4", "--temperature-step-c", "0", "--drops", "80"],
            "must be > 0",
        ),
    ],
)
def test_cli_chosen_series_refusals_one_line_exit_2(extra, words):
    test_cli_bad_input_one_line_exit_2(extra, words)
