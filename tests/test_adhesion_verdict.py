"""Issue 18 items 1 and 6: adhesion is a verdict, and nothing is invented.

Golf ball on marble and marbles on paper entered as ``clean`` (tests/real_like.py cases 1 and 8) give
``no_adhesion`` and nulls, with the reason, in every output; α0 is that of h' = α0·h; the paper-rubber
control keeps its adhesion; ``predict --params`` refuses a fit that did not determine adhesion unless told
what to assume, and ``plan`` refuses a guess under which n is not determinable.  The false-alarm rate is
measured by benchmarks/adhesion_verdict.py; a small seeded subset is checked here.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import real_like
from typer.testing import CliRunner

import reboundfit
from reboundfit.campaign.read import as_sources, read_campaign
from reboundfit.cli.app import register_commands
from reboundfit.fitting.joint import ADHESION_P, fit_joint
from reboundfit.report.figures.context import FigureContext
from reboundfit.report.terminal import format_summary

ADHESIVE = ("n", "kw", "w", "beta", "psi")


def campaign_of(c: real_like.RealLike):
    sources = as_sources([c.drops], "drops") + (as_sources([c.critical], "critical") if c.critical is not None else [])
    return read_campaign(sources, warnings=[])


def rows(path: Path) -> dict[str, dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as fh:
        r = list(csv.DictReader(fh))
    key = "name" if "name" in r[0] else "indenter"
    return {row[key]: row for row in r}


@pytest.fixture(scope="module")
def golf_report(tmp_path_factory):
    c = real_like.golf_on_marble(seed=0)
    out = tmp_path_factory.mktemp("golf") / "report"
    result = reboundfit.fit(c.drops, c.critical)
    result.write(out)
    return c, result, out


def test_golf_on_marble_is_no_adhesion_with_nulls_everywhere(golf_report):
    c, result, out = golf_report
    adh = result.joint.adhesion
    assert adh.verdict == "no_adhesion" and adh.method == "chibar2" and adh.df == 2 and adh.p_value >= ADHESION_P
    rep = json.loads((out / "report.json").read_text(encoding="utf-8"))
    # report.json: null at the top, with the reason; the verdict; no h_c and no peers' figures
    assert rep["adhesion"]["verdict"] == "no_adhesion" and rep["adhesion"]["p_value"] >= ADHESION_P
    for name in ADHESIVE:
        assert rep[name] is None, name
        assert rep["null_reasons"][name].startswith("no_adhesion:"), name
        assert rep["joint_fit"]["parameters"][name]["value"] is None
    (ind,) = rep["indenters"]
    assert ind["critical_height_m"]["fitted"] is None and ind["critical_height_m"]["fitted_stderr"] is None
    assert ind["critical_height_m"]["fitted_reason"].startswith("no_adhesion:")
    assert ind["peers"]["thornton_ning"] is None and ind["peers"]["reason"].startswith("no_adhesion:")
    assert rep["joint_fit"]["free_hc"] is None
    assert [w["code"] for w in rep["warnings"]].count("no_adhesion") == 1
    # the rejected model's values at their bounds are not shown, not even in a note
    assert not any(w["code"] == "at_bound" for w in rep["warnings"])
    # α0: the null model's, near the truth, with its stderr
    a0 = rep["alpha0"]
    assert a0["stderr"] > 0 and abs(a0["value"] - c.truth["alpha0"]) < 4 * a0["stderr"]
    assert a0["ci_low"] < a0["value"] < a0["ci_high"]
    # parameters.csv and indenters.csv: empty cells and the reason
    p = rows(out / "parameters.csv")
    assert float(p["alpha0"]["value"]) == pytest.approx(a0["value"], rel=1e-12) and p["alpha0"]["reason"] == ""
    for name in ADHESIVE:
        assert p[name]["value"] == "" and p[name]["stderr"] == "" and p[name]["reason"].startswith("no_adhesion:")
    g = rows(out / "indenters.csv")["golf"]
    for col in ("hc_fitted_m", "hc_fitted_stderr_m", "hc_thornton_ning_m", "v_s_thornton_ning_m_s"):
        assert g[col] == "", col
    assert g["hc_fitted_reason"].startswith("no_adhesion:")
    # report.md and the terminal say it, and print no adhesion number
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "**Adhesion**: **not supported**" in md and "| n | 1 | 0.55 (assumed in Eq 17) | — (no adhesion) |" in md
    assert "| golf | 42.7 | 45.9 | — | — | — (no adhesion) |" in md
    assert "1e-08" not in md and "e-16" not in md and "e-319" not in md
    term = format_summary(result)
    assert "adhesion: NO" in term and term.count("— (no adhesion)") >= 6
    assert "1e-08" not in term and "e-16" not in term
    # the figures draw no adhesive model and no h_c
    ctx = FigureContext(result)
    assert ctx.pset is None and ctx.hc_fit == {} and ctx.curve("golf", np.array([1.0])) is None
    assert (out / "figures" / "fig4_rebound.png").is_file()
    assert not (out / "figures" / "fig5_critical_height.png").exists()
    # the residuals are those of h' = α0·h, labelled as the drops were entered
    assert set(result.joint.residuals.block) == {"clean"} and result.joint.fitted == ["alpha0"]


def test_marbles_on_paper_is_no_adhesion_and_alpha0_near_truth():
    c = real_like.marbles_on_paper(seed=0)
    result = reboundfit.fit(c.drops, c.critical)
    j = result.joint
    assert j.adhesion.verdict == "no_adhesion"
    assert all(j.value(nm) is None and j.parameters[nm].reason.startswith("no_adhesion") for nm in ADHESIVE)
    assert abs(j.value("alpha0") - 0.42) < 4 * j.stderr("alpha0")
    assert all(r.critical_height_fitted_m is None for r in j.indenters)
    assert result.joint_parameter_set() is None


def test_paper_rubber_control_keeps_adhesion():
    c = real_like.paper_rubber_control(seed=0)
    j = reboundfit.fit(c.drops, c.critical, **c.fit_options).joint
    assert j.adhesion.verdict == "adhesion" and j.adhesion.method == "direct"  # stuck drops, measured h_c
    assert abs(j.value("n") - 0.55) < 3 * j.stderr("n") and abs(j.value("kw") - 35.15) < 3 * j.stderr("kw")


def steel(seed: int, hc3_mm: float | None) -> real_like.RealLike:
    """Balls 3 and 6, talc and clean at 2 cm-1 m, bounces only; Eq 22 with ball 3's h_c (None: no adhesion)."""
    rng = real_like._rng(seed, f"test_steel_{hc3_mm}")
    mat = {"young_modulus": 0.89e6, "poisson": 0.5}
    d3, m3 = real_like.TABLE_I["ball3"]
    kw = None
    if hc3_mm is not None:
        hc_paper = real_like.critical_height_m(d3, m3, alpha0=0.625, n=0.55, kw=35.15, **mat)
        kw = 35.15 * (hc3_mm * 1e-3 / hc_paper) ** 0.435
    out: list = []
    for surface in ("talc", "clean"):
        for name in ("ball3", "ball6"):
            d, m = real_like.TABLE_I[name]
            h = real_like._grid((20, 50, 100, 200, 350, 500, 750, 1000), 2)
            mean = 0.625 * h
            if surface == "clean" and kw is not None:
                hc = real_like.critical_height_m(d, m, alpha0=0.625, n=0.55, kw=kw, **mat)
                mean = real_like.eq22_m(h * 1e-3, hc, 0.625, 0.55) * 1e3
            out += real_like._rows(name, (d, m), surface, h, real_like._draw_rebounds(rng, h, mean, 0.3, 0.015, 0.1))
    return real_like.RealLike("steel", real_like._frame(out), None, {}, fit_options=mat)


def test_bounces_only_adhesion_is_found_by_the_test():
    c = steel(0, hc3_mm=1.0)  # h_c of ball 3: 1 mm, every drop 20 times above it or more
    fit = fit_joint(campaign_of(c), intervals="covariance", compare_free_hc=False, **c.fit_options)
    assert fit.adhesion.verdict == "adhesion" and fit.adhesion.method == "chibar2"
    assert fit.adhesion.p_value < 1e-6 and fit.value("kw") is not None and fit.value("n") is not None


def test_rising_alpha0_without_adhesion_is_not_read_as_adhesion():
    # Issue 18 item 1: the null is the rate-dependent alpha0 when the data have one.  Seed 1: against the
    # constant-alpha0 null its rising h'/h gave "adhesion" (p = 9e-79); alpha0_rate_dependent fires, the
    # test is redone with alpha0(v) in both models, and the verdict is no adhesion with m > 0 reported.
    c = real_like.rising_no_adhesion(seed=1)
    fit = fit_joint(campaign_of(c), intervals="covariance", compare_free_hc=False, **c.fit_options)
    assert fit.adhesion.verdict == "no_adhesion", fit.adhesion.reason
    assert "alpha0(v)" in fit.adhesion.reason or "α0(v)" in fit.adhesion.reason
    assert all(fit.value(nm) is None for nm in ADHESIVE)
    m = fit.parameters["m"]
    assert m.value is not None and abs(m.value - c.truth["m"]) < 3 * m.stderr
    codes = [w.code for w in fit.warnings]
    assert "no_adhesion" in codes and "alpha0_rate_dependent" in codes
    assert any(w.code == "fit_note" and "adhesion tested with alpha0(v)" in w.message for w in fit.warnings)


@pytest.mark.parametrize(
    "make, seeds, allowed",
    [
        (lambda s: steel(s, None), range(20), 1),
        (lambda s: real_like.golf_on_marble(seed=s), range(1, 2), 0),
        (lambda s: real_like.marbles_on_paper(seed=s), range(1, 3), 0),
    ],
    ids=["steel", "golf", "marbles"],
)
def test_no_false_adhesion_on_a_seeded_subset(make, seeds, allowed):
    # benchmarks/adhesion_verdict.py measures the rate over 200 seeds (about 1 % at p < 0.01 for the steel
    # layout, 0 of 200 for golf and marbles); here at most `allowed` false alarms (seed 10 of steel is one,
    # p = 0.009), and every "no adhesion" leaves the adhesive parameters null
    alarms = []
    for s in seeds:
        c = make(s)
        fit = fit_joint(campaign_of(c), intervals="covariance", compare_free_hc=False, **c.fit_options)
        if fit.adhesion.verdict == "adhesion":
            alarms.append((s, fit.adhesion.p_value))
            continue
        assert fit.adhesion.verdict == "no_adhesion", (s, fit.adhesion.reason)
        assert all(fit.value(nm) is None for nm in ADHESIVE)
    assert len(alarms) <= allowed, alarms


def test_talc_only_is_not_tested():
    c = real_like.no_adhesion_control(seed=0)
    j = reboundfit.fit(c.drops, c.critical).joint
    assert j.adhesion.verdict == "not_tested" and j.value("n") is None
    assert j.parameters["kw"].reason.startswith("underdetermined")


# ------------------------------------------------------------------------- predict and plan


@pytest.fixture(scope="module")
def app():
    return register_commands()


def test_predict_refuses_a_fit_without_adhesion(golf_report, app):
    _, _, out = golf_report
    params = str(out / "report.json")
    r = CliRunner().invoke(app, ["predict", "--ball", "3", "--params", params])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "did not determine n, ⟨k·w⟩" in r.output and "no_adhesion" in r.output
    assert "--assume-paper-adhesion" in r.output and "critical height" not in r.output
    only_n = CliRunner().invoke(app, ["predict", "--ball", "3", "--params", params, "--n", "0.5"])
    assert only_n.exit_code == 2 and "did not determine ⟨k·w⟩" in only_n.output


def test_predict_goes_on_when_told_and_says_so(golf_report, app):
    _, result, out = golf_report
    params = str(out / "report.json")
    r = CliRunner().invoke(app, ["predict", "--ball", "3", "--params", params, "--assume-paper-adhesion", "--json"])
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert obj["parameters"]["n"]["value"] == 0.55 and obj["parameters"]["kw"]["value"] == 35.15
    assert obj["parameters"]["alpha0"]["value"] == result.joint.value("alpha0")  # the fit's own α0
    assert obj["critical_height_interval_m"] is None  # the fit's covariance does not cover the paper's n, kw
    assert "the paper's (--assume-paper-adhesion), not the fit's" in r.stderr and "covariance is not used" in r.stderr
    given = CliRunner().invoke(app, ["predict", "--ball", "3", "--params", params, "--n", "0.5", "--kw", "30"])
    assert given.exit_code == 0, given.output
    assert "n = 0.5 is given, not the fit's" in given.stderr and "⟨k·w⟩ = 30 is given" in given.stderr
    assert "from the fit's covariance" not in given.stdout


def test_predict_refuses_a_talc_only_fit(tmp_path, app):
    c = real_like.no_adhesion_control(seed=0)
    out = tmp_path / "talc"
    reboundfit.fit(c.drops, c.critical).write(out, plots=False)
    r = CliRunner().invoke(app, ["predict", "--ball", "3", "--params", str(out / "report.json")])
    assert r.exit_code == 2 and "did not determine n, ⟨k·w⟩" in r.output and "critical height" not in r.output


def test_plan_refuses_a_guess_without_adhesion(golf_report, app):
    _, _, out = golf_report
    r = CliRunner().invoke(app, ["plan", "--indenters", "ball3,ball6", "--drops", "60", "--guess", "kw=1e-8"])
    assert r.exit_code == 2 and "n is not determinable" in r.output and "σ(n)" in r.output
    assert "plan:" not in r.output
    r = CliRunner().invoke(
        app, ["plan", "--indenters", "golf:42.7:45.9", "--drops", "60", "--params", str(out / "report.json")]
    )
    assert r.exit_code == 2 and "did not determine n, ⟨k·w⟩" in r.output and "--guess" in r.output
    ok = CliRunner().invoke(app, ["plan", "--indenters", "ball3,ball6", "--drops", "60"])
    assert ok.exit_code == 0, ok.output
