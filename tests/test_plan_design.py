"""``rebound plan``: the Fisher information, the design, the check, the sheet and the CLI.

The rubber is unlike the paper's (n = 0.3, α0 = 0.8, E = 3 MPa, ⟨k·w⟩ = 50), with 3 % + 0.5 mm noise.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reboundfit.campaign.read import read_campaign
from reboundfit.catalog import CATALOG, Indenter
from reboundfit.diagnostics import ReboundError
from reboundfit.fitting.likelihood import ErrorModel, build_problem
from reboundfit.params import ParameterSet
from reboundfit.plan import PlanRequest, drop_information, parse_criterion, parse_targets, plan_campaign
from reboundfit.plan.design import Design, check_plan, optimise, simulate_plan
from reboundfit.plan.sheet import COLUMNS, plan_dict, write_sheet

ROOT = Path(__file__).resolve().parents[1]
RUBBER = ParameterSet(3e6, 0.5, 0.8, 0.3, 1440.0, 50.0, name="lively")
NOISE = ErrorModel(rebound_abs=0.5e-3, rebound_rel=0.03)
BALLS = tuple(CATALOG[n] for n in ("ball1", "ball3", "ball6"))


def request(**changes) -> PlanRequest:
    base = PlanRequest(RUBBER, BALLS, 60, 0.01, 1.0, NOISE)
    return replace(base, **changes)


@pytest.fixture(scope="module")
def plan():
    return plan_campaign(request())


# ------------------------------------------------------------------ information
def test_talc_information_is_h_over_sigma_squared():
    h = np.array([0.05, 0.4])
    di = drop_information(BALLS, [0, 2], np.array(["talc", "talc"], dtype=object), h, RUBBER, NOISE)
    sig = NOISE.rebound_sigma(RUBBER.alpha0 * h)
    assert di.info[:, 0, 0] == pytest.approx((h / sig) ** 2, rel=1e-12)
    assert np.all(di.info[:, 1:, :] == 0) and np.all(di.p_stick == 0)


def test_clean_information_matches_the_fits_likelihood_by_finite_differences():
    """φ²/(ΦΦ̄)·∂z∂zᵀ + Φ(z)·JᵀJ equals E[score scoreᵀ] of the fit's own residuals (ln L = −r²/2)."""
    ind = CATALOG["ball3"]
    theta = np.array([RUBBER.alpha0, RUBBER.n, math.log(RUBBER.kw)])
    from reboundfit.equations.model import indenter_critical_height

    hc = indenter_critical_height(ind, RUBBER)
    for h in (0.99 * hc, 1.02 * hc, 1.5 * hc):
        di = drop_information((ind,), [0], np.array(["clean"], dtype=object), [h], RUBBER, NOISE)
        camp_b = _one(ind, h, 0.5 * h)  # placeholder bounce
        camp_s = _one(ind, h, 0.0)
        pb = build_problem(camp_b, RUBBER.elastic_constant, NOISE).reweighted(theta[None], NOISE)
        ps = build_problem(camp_s, RUBBER.elastic_constant, NOISE)

        def grad(f, th):
            g = np.zeros(3)
            for j in range(3):
                d = np.zeros(3)
                d[j] = 1e-6 * max(1.0, abs(th[j]))
                g[j] = (f(th + d) - f(th - d)) / (2 * d[j])
            return g

        def blocks(prob, th, name):
            r, _ = prob.evaluate(th[None], jacobian=False)
            return r[0][prob.residual_blocks() == name]

        def log_pb(th, prob=pb):
            return -0.5 * float(np.sum(blocks(prob, th, "bounce") ** 2))

        def log_ps(th, prob=ps):
            return -0.5 * float(np.sum(blocks(prob, th, "stuck") ** 2))

        def gauss(th, prob=pb):
            return float(blocks(prob, th, "clean")[0])

        p_b = math.exp(log_pb(theta))
        expected = np.zeros((3, 3))
        for lp, p in ((log_pb, p_b), (log_ps, 1.0 - p_b)):
            g = grad(lp, theta)
            expected += p * np.outer(g, g)
        gj = grad(gauss, theta)
        expected += p_b * np.outer(gj, gj)
        assert di.info[0] == pytest.approx(expected, rel=1e-4, abs=1e-6 * np.abs(expected).max())
        assert di.p_stick[0] == pytest.approx(1.0 - p_b, rel=1e-9, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    h=st.lists(st.floats(1e-3, 2.0), min_size=1, max_size=6),
    which=st.integers(0, 2),
    n=st.floats(0.1, 1.5),
    kw=st.floats(1.0, 500.0),
)
def test_information_is_symmetric_positive_semidefinite(h, which, n, kw):
    p = RUBBER.with_(n=n, kw=kw)
    surf = np.array(["clean", "talc"] * len(h), dtype=object)[: len(h)]
    di = drop_information(BALLS, [which] * len(h), surf, h, p, NOISE)
    assert np.all(np.isfinite(di.info))
    assert np.allclose(di.info, np.swapaxes(di.info, 1, 2))
    for m in di.info:
        ev = np.linalg.eigvalsh(m)
        assert ev.min() >= -1e-9 * max(ev.max(), 1e-300)
    assert np.all((di.p_stick >= 0) & (di.p_stick <= 1))


def _one(ind, h, y):
    from reboundfit.campaign.data import Campaign, CriticalHeights, Drops

    d = Drops(np.array([ind.name], dtype=object), np.array(["clean"], dtype=object), np.array([h]), np.array([y]))
    return Campaign(d, CriticalHeights(np.zeros(0, dtype=object), np.zeros(0)), {ind.name: ind})


# ------------------------------------------------------------------ design
def test_plan_beats_the_naive_design_for_n(plan):
    assert plan.predicted["n"] is not None and plan.naive_stderr["n"] is not None
    assert plan.predicted["n"] < plan.naive_stderr["n"] / 2
    # ... also when the guess is off by ±30 % (the default criterion hedges against it)
    for row in plan.sensitivity:
        assert row["plan"]["n"] is not None and row["plan"]["n"] < row["naive"]["n"], row["scenario"]


def test_design_uses_the_budget_within_the_limits_sorted_for_the_lab(plan):
    d = plan.design
    assert len(d) == 60 == len(plan.naive)
    assert np.all((d.height >= 0.01) & (d.height <= 1.0))
    talc = d.surface == "talc"
    assert not np.any(np.diff(talc.astype(int)) < 0)  # clean first, then talc
    for s in (False, True):
        w, h = d.which[talc == s], d.height[talc == s]
        key = w * 10.0 + np.log10(h) / 10
        assert np.all(np.diff(key) >= 0)  # by indenter, then rising height
    assert plan.sensitivity[0]["scenario"] == "guess" and len(plan.sensitivity) == 5


def test_local_design_is_best_at_the_guess_and_robust_one_survives_a_wrong_guess(plan):
    local = plan_campaign(request(robust=False))
    assert local.predicted["n"] <= plan.predicted["n"] * 1.001
    kw_up = next(r for r in plan.sensitivity if r["scenario"].startswith("⟨k·w⟩ +"))
    assert kw_up["plan"]["n"] is not None


def test_exchange_does_not_lose_to_a_random_design_of_the_same_budget():
    req = request(criterion=parse_criterion("d-optimal"), robust=False)
    best = optimise(req)
    d_best = np.linalg.det(best.information(req).info.sum(axis=0))
    rng = np.random.default_rng(3)
    for _ in range(5):
        h = np.exp(rng.uniform(math.log(0.01), math.log(1.0), 60))
        w = rng.integers(0, 3, 60)
        s = np.where(rng.random(60) < 0.25, "talc", "clean").astype(object)
        rnd = Design.of(w, s, h)
        assert np.linalg.det(rnd.information(req).info.sum(axis=0)) < d_best


def test_target_gives_the_smallest_budget_that_reaches_it():
    tgt = parse_targets(["n=0.01"])
    p = plan_campaign(request(robust=False), tgt)
    n_drops = p.request.drops
    assert p.predicted["n"] <= 0.01
    below = optimise(replace(p.request, drops=n_drops - 1))
    assert below.stderr(p.request)["n"] > 0.01
    rel = plan_campaign(request(robust=False), parse_targets(["kw=1%"]))
    assert rel.predicted["kw"] <= 0.01 * RUBBER.kw


@pytest.mark.parametrize("bad", ["x=1", "n", "n=-1", "n=abc"])
def test_bad_targets_are_refused(bad):
    with pytest.raises(ReboundError):
        parse_targets([bad])


def test_unreachable_design_is_refused_with_the_critical_heights():
    stiff = RUBBER.with_(kw=5000.0)  # every h_c far above 1 m: every drop sticks
    with pytest.raises(ReboundError, match="h_c"):
        plan_campaign(request(params=stiff))


# ------------------------------------------------------------------ the promise holds
@pytest.mark.parametrize(("criterion", "robust"), [("n", True), ("d-optimal", False)])
def test_predicted_errors_agree_with_the_simulated_scatter(criterion, robust):
    p = plan_campaign(request(criterion=parse_criterion(criterion), robust=robust))
    c = check_plan(p, 120, seed=11)
    assert c["converged"] >= 115
    for nm in ("alpha0", "n", "kw"):
        assert 0.7 < c["ratio"][nm] < 1.3, (nm, c["empirical_stderr"][nm], c["predicted_stderr"][nm])
        # The fit is not unbiased on every design (drops just above h_c, where the simulated rebound is a
        # truncated normal, pull n by up to ~1.4 sigma on the local D-optimal design): a gross check only.
        assert abs(c["mean"][nm] - c["truth"][nm]) < 2 * c["predicted_stderr"][nm]


def test_plan_beats_naive_on_simulated_campaigns_too(plan):
    naive = replace(plan, design=plan.naive, predicted=plan.naive_stderr)
    c_plan = check_plan(replace(plan), 60, seed=5)
    c_naive = check_plan(naive, 60, seed=5)
    assert c_plan["empirical_stderr"]["n"] < c_naive["empirical_stderr"]["n"] / 2


# ------------------------------------------------------------------ sheet
def test_sheet_round_trips_through_the_fit_reader(tmp_path):
    odd = Indenter("cap $x$_1", 5e-3, 0.5e-3)  # a user's name with TeX-like characters, drawn literally
    req = request(indenters=(*BALLS, odd), drops=40, criterion=parse_criterion("d-optimal"))
    p = plan_campaign(req)
    pyplot_before = "matplotlib.pyplot" in sys.modules
    write_sheet(p, tmp_path, seed=1)
    if not pyplot_before:
        assert "matplotlib.pyplot" not in sys.modules  # a Figure of its own, no global pyplot state
    assert {f.name for f in tmp_path.iterdir()} == {"plan.csv", "plan.md", "plan.png", "plan.json"}
    sample = (ROOT / "sample_data" / "synthetic_paper_campaign" / "drops.csv").read_text().splitlines()[0]
    with open(tmp_path / "plan.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert ",".join(rows[0]) == sample == ",".join(COLUMNS)
    assert len(rows) == 41 and all(r[5] == "" for r in rows[1:])
    # the lab fills the rebound column (0 for a ball that stuck)
    sim = simulate_plan(req, p.design, seed=4)
    assert np.any(sim.drops.rebound_height == 0)
    for r, y in zip(rows[1:], sim.drops.rebound_height, strict=True):
        r[5] = f"{y * 1e3:.6g}"
    filled = tmp_path / "filled.csv"
    with open(filled, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)
    back = read_campaign(filled)
    got = sorted(
        zip(back.drops.indenter, back.drops.surface, back.drops.drop_height, back.drops.rebound_height, strict=True)
    )
    want = sorted(
        zip(sim.drops.indenter, sim.drops.surface, sim.drops.drop_height, sim.drops.rebound_height, strict=True)
    )
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        assert a[:2] == b[:2] and a[2] == pytest.approx(b[2], rel=1e-12) and a[3] == pytest.approx(b[3], rel=1e-5)
    assert back.indenters[odd.name].diameter == pytest.approx(odd.diameter)
    text = (tmp_path / "plan.md").read_text()
    assert "naive" in text and "If the guess is wrong" in text


def test_json_object_shape(plan):
    obj = plan_dict(plan, seed=0)
    assert {"drops", "predicted_stderr", "naive_stderr", "config"} <= set(obj)
    assert len(obj["drops"]) == 60
    assert all(set(d) == {"indenter", "diameter_mm", "mass_g", "surface", "drop_height_mm"} for d in obj["drops"])
    assert set(obj["predicted_stderr"]) == set(obj["naive_stderr"]) == {"alpha0", "n", "kw"}
    assert obj["config"]["guess"] == {"alpha0": 0.8, "n": 0.3, "kw": 50.0}
    assert obj["config"]["sigma_abs_mm"] == 0.5 and obj["config"]["drops"] == 60
    json.dumps(obj)


# ------------------------------------------------------------------ CLI
def rebound(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True)


GOOD = ["plan", "--indenters", "ball1,ball3,ball6", "--young-modulus", "3e6", "--guess", "alpha0=0.8",
        "--guess", "n=0.3", "--guess", "kw=50", "--sigma-abs-mm", "0.5"]  # fmt: skip


def test_cli_json_and_out_folder(tmp_path):
    r = rebound(*GOOD, "--drops", "30", "--json", "--check", "4", "--out", str(tmp_path / "p"))
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert len(obj["drops"]) == 30 and obj["predicted_stderr"]["n"] < obj["naive_stderr"]["n"]
    assert obj["check"]["campaigns"] == 4 and set(obj["check"]["empirical_stderr"]) == {"alpha0", "n", "kw"}
    assert (tmp_path / "p" / "plan.csv").exists()
    again = rebound(*GOOD, "--drops", "30", "--out", str(tmp_path / "p"))
    assert again.returncode == 2 and "--force" in again.stderr


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--drops", "30", "--guess", "q=1"], "unknown parameter 'q'"),
        (["--drops", "30", "--guess", "m=1"], "inside the fit's bounds"),
        (["--drops", "30", "--indenters", "ball9"], "unknown indenter 'ball9'"),
        (["--drops", "30", "--min-height-mm", "500", "--max-height-mm", "500"], "--max-height-mm"),
        (["--drops", "0"], "--drops"),
        (["--drops", "30", "--indenters", "ball3:5:0.5"], "Table I name"),
        (["--drops", "30", "--indenters", "cap:5"], "NAME:D_MM:M_G"),
        (["--drops", "30", "--optimise", "q"], "unknown parameter 'q'"),
    ],
)
def test_cli_bad_input_one_line_exit_2(extra, words):
    r = rebound(*GOOD, *extra)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.stderr
    assert words in lines[0]


def test_check_gives_the_same_numbers_whatever_the_executor(plan):
    # Campaign i is simulated from the i-th seed state and the fits are pooled in that order: the
    # executor (here 2 threads; the CLI's --jobs spawns processes) changes nothing but the time.
    from concurrent.futures import ThreadPoolExecutor

    seen: list[int] = []
    serial = dict(check_plan(replace(plan), 20, seed=3, progress=seen.append))
    with ThreadPoolExecutor(2) as pool:
        pooled = dict(check_plan(replace(plan), 20, seed=3, executor=pool))
    assert sum(seen) == 20 and len(seen) == 3  # chunks of 8, 8 and 4 campaigns
    del serial["time_s"], pooled["time_s"]
    assert pooled == serial


def test_cli_check_with_jobs_2_matches_jobs_1():
    runs = [rebound(*GOOD, "--drops", "30", "--json", "--check", "16", "--jobs", j) for j in ("1", "2")]
    checks = []
    for r in runs:
        assert r.returncode == 0 and r.stderr == "", r.stderr
        checks.append(json.loads(r.stdout)["check"])
        del checks[-1]["time_s"]
    assert checks[0] == checks[1] and checks[0]["campaigns"] == 16


# ------------------------------------------------------------------ rate-dependent α0(v) = α0 (v/v_ref)^m
def test_power_talc_information_has_the_m_row_of_the_fits_model():
    """On talc h' = α0 (v/v_ref)^m h: ∂h'/∂m = h' ln(v/v_ref), so I_mm = (h' ln(v/v_ref) / σ(h'))²."""
    h, m, v_ref = np.array([0.05, 0.4]), 0.1, 2.0
    talc = np.array(["talc", "talc"], dtype=object)
    di = drop_information(BALLS, [0, 2], talc, h, RUBBER, NOISE, alpha0_rate=(m, v_ref))
    log_v = np.log(np.sqrt(2 * 9.80665 * h) / v_ref)
    hp = RUBBER.alpha0 * np.exp(m * log_v) * h
    sig = NOISE.rebound_sigma(hp, talc=True)
    assert di.info.shape == (2, 4, 4)
    assert di.info[:, 3, 3] == pytest.approx((hp * log_v / sig) ** 2, rel=1e-9)
    assert di.rebound == pytest.approx(hp, rel=1e-12)


def test_power_guess_moves_the_plan_and_costs_precision_on_n():
    const = plan_campaign(request(drops=40))
    flat = plan_campaign(request(drops=40, alpha0_rate=(0.0, None)))
    steep = plan_campaign(request(drops=40, alpha0_rate=(0.1, None)))
    assert set(flat.predicted) == {"alpha0", "n", "kw", "m"} and set(const.predicted) == {"alpha0", "n", "kw"}
    # m = 0 under the power model is one parameter more than the constant model: n can only get worse,
    # on the constant model's own design and on the power model's optimal one.
    on_const_design = const.design.stderr(flat.request)
    assert on_const_design["n"] >= const.predicted["n"] * (1 - 1e-9)
    assert flat.predicted["n"] >= const.predicted["n"] * (1 - 1e-9)
    differs = not np.array_equal(steep.design.height, flat.design.height)
    assert differs or abs(steep.predicted["n"] / flat.predicted["n"] - 1) > 0.02
    # v_ref is the one the fit will take on the planned drops (geometric mean talc impact speed)
    talc = steep.design.height[steep.design.surface == "talc"]
    assert steep.request.alpha0_rate[1] == pytest.approx(np.exp(np.mean(0.5 * np.log(2 * 9.80665 * talc))))


def test_power_plan_check_scatter_agrees_with_the_prediction():
    p = plan_campaign(request(drops=40, alpha0_rate=(0.08, None)))
    c = check_plan(p, 20, seed=2)
    assert c["converged"] >= 18 and set(c["ratio"]) == {"alpha0", "n", "kw", "m"}
    for nm in ("alpha0", "n", "kw", "m"):
        # 20 campaigns: the sample std is within ~±16 % (1 sigma) of the true one; 0.55-1.5 is ~3 sigma.
        assert 0.55 < c["ratio"][nm] < 1.5, (nm, c["empirical_stderr"][nm], c["predicted_stderr"][nm])
    # the simulated campaigns carry m: its mean is within one predicted stderr (≈ 4.5 sigma of a mean of 20)
    assert abs(c["mean"]["m"] - 0.08) < c["predicted_stderr"]["m"]


def test_power_guess_from_a_power_report_and_from_guess(tmp_path):
    from reboundfit.plan.design import build_request

    rep = {"alpha0": {"value": 0.8}, "n": {"value": 0.3}, "kw": {"value": 50.0},
           "m": {"value": 0.07, "stderr": 0.01}, "v_ref": {"value": 2.5}, "joint_fit": {}}  # fmt: skip
    path = tmp_path / "report.json"
    path.write_text(json.dumps(rep))
    kw = {"indenters": "ball3,ball6", "drops": 30, "min_height_mm": 10.0, "max_height_mm": 1000.0}
    req, _ = build_request(**kw, params_file=path)
    assert req.alpha0_rate == (0.07, 2.5) and req.params.alpha0 == 0.8
    req, _ = build_request(**kw, params_file=path, guess=["m=0.02"])
    assert req.alpha0_rate == (0.02, 2.5)
    req, _ = build_request(**kw, guess=["m=0.02", "v_ref=3"])
    assert req.alpha0_rate == (0.02, 3.0)
    assert build_request(**kw)[0].alpha0_rate is None
    with pytest.raises(ReboundError, match="v_ref needs m"):
        build_request(**kw, guess=["v_ref=3"])
    # a given v_ref: α0 moves along the same α0(v) curve to the fit's v_ref on the planned drops
    p = plan_campaign(build_request(**kw, guess=["m=0.1", "v_ref=3"])[0])
    v_fit = p.request.alpha0_rate[1]
    from reboundfit.params import PAPER

    assert p.request.params.alpha0 == pytest.approx(PAPER.alpha0 * (v_fit / 3.0) ** 0.1)


def test_cli_power_guess_reports_m():
    r = rebound(*GOOD, "--drops", "30", "--json", "--guess", "m=0.05")
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert set(obj["predicted_stderr"]) == {"alpha0", "n", "kw", "m"}
    assert obj["config"]["guess"]["m"] == 0.05 and obj["config"]["guess"]["v_ref_m_s"] > 0
