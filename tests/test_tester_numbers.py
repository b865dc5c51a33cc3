"""The testers' vocabulary (issue 19, items 7 and 8): R = 100·α0 and e0 = √α0 with their errors, the
per-height table heights.csv, and the test conditions carried from fit.toml / --condition to every report."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from reboundfit.fitting.result import JointParameter
from reboundfit.fitting.result import tester_parameters as derive  # not collected as a test
from reboundfit.outputs import read_manifest
from reboundfit.params import PAPER
from reboundfit.report.batch_summary import SUMMARY_COLUMNS, render_summary_md, summary_row, write_summary_csv
from reboundfit.report.tables import HEIGHT_COLUMNS
from reboundfit.run.fit import run_fit
from reboundfit.settings import FitSettings
from reboundfit.simulation.closed_form import synthetic_campaign
from reboundfit.units import STANDARD_GRAVITY

CONDITIONS = {"temperature_c": 23.0, "thickness_mm": 12.5, "operator": "A|B <x>", "lot": 17}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    camp = synthetic_campaign(PAPER, ["ball2", "ball3", "ball6"], clean_factors=(0.7, 1.5, 3.0, 6.0), seed=3)
    out = tmp_path_factory.mktemp("testers") / "out"
    result = run_fit(camp, out, files=["<campaign>"], plots=False, settings=FitSettings(conditions=CONDITIONS))
    return result, out


def read(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_delta_method_and_the_mapped_interval():
    a0 = JointParameter(0.64, 0.01, 0.62, 0.66, "1")
    t = derive(a0)
    r, e = t["resilience_percent"], t["restitution"]
    assert (r.value, r.stderr, r.ci_low, r.ci_high) == pytest.approx((64.0, 1.0, 62.0, 66.0)) and r.unit == "%"
    assert e.value == pytest.approx(0.8) and e.stderr == pytest.approx(0.01 / 1.6)
    assert (e.ci_low, e.ci_high) == pytest.approx((math.sqrt(0.62), math.sqrt(0.66)))
    # the delta method against a Monte Carlo of a normal α0 (small σ: the two agree to a few %)
    draws = np.random.default_rng(1).normal(0.64, 0.01, 200_000)
    assert np.std(np.sqrt(draws)) == pytest.approx(e.stderr, rel=0.02)
    none = derive(JointParameter(None, None, None, None, "1", "at_bound: alpha0 at 1"))
    assert all(p.value is None and p.reason == "at_bound: alpha0 at 1" for p in none.values())
    held = derive(JointParameter(0.5, None, None, None, "1"))["restitution"]
    assert held.value == pytest.approx(math.sqrt(0.5)) and held.stderr is None and held.ci_low is None


def test_resilience_and_restitution_in_json_csv_and_markdown(written):
    _, out = written
    rep = json.loads((out / "report.json").read_text(encoding="utf-8"))
    a0 = rep["alpha0"]
    assert rep["resilience_percent"]["value"] == pytest.approx(100 * a0["value"])
    assert rep["resilience_percent"]["stderr"] == pytest.approx(100 * a0["stderr"])
    assert rep["restitution"]["value"] == pytest.approx(math.sqrt(a0["value"]))
    assert rep["restitution"]["stderr"] == pytest.approx(a0["stderr"] / (2 * math.sqrt(a0["value"])))
    assert rep["restitution"]["ci_high"] == pytest.approx(math.sqrt(a0["ci_high"]))
    assert rep["resilience_percent"]["unit"] == "%"
    rows = {r["name"]: r for r in read(out / "parameters.csv")}
    assert float(rows["resilience_percent"]["value"]) == pytest.approx(100 * a0["value"])
    assert float(rows["restitution"]["stderr"]) == pytest.approx(rep["restitution"]["stderr"])
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "| R | % |" in md and "| e0 | 1 |" in md


def test_heights_csv_groups_every_drop_once(written):
    result, out = written
    rows = read(out / "heights.csv")
    assert tuple(rows[0]) == HEIGHT_COLUMNS
    d = result.campaign.drops
    assert sum(int(r["n_drops"]) for r in rows) == d.drop_height.size
    assert sum(int(r["n_stuck"]) for r in rows) == int((d.rebound_height == 0).sum())
    for r in rows:
        sel = (d.indenter == r["indenter"]) & (d.surface == r["surface"])
        sel &= np.abs(d.drop_height * 1e3 - float(r["drop_height_mm"])) < 0.6
        up = d.rebound_height[sel & (d.rebound_height > 0)]
        assert int(r["n_drops"]) == int(sel.sum())
        h = float(r["drop_height_mm"]) * 1e-3
        assert float(r["impact_speed_m_s"]) == pytest.approx(math.sqrt(2 * STANDARD_GRAVITY * h))
        if up.size:
            assert float(r["rebound_median_mm"]) == pytest.approx(np.median(up) * 1e3)
            assert float(r["restitution_median"]) == pytest.approx(np.median(np.sqrt(up / h)), rel=1e-9)
        else:
            assert r["rebound_median_mm"] == r["ratio_median"] == r["restitution_median"] == ""
        assert (r["rebound_sd_mm"] == "") == (up.size < 2)
    assert "heights.csv" in read_manifest(out)["files"]
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "`heights.csv`" in md[md.index("## Files") :]


def test_conditions_reach_report_json_md_and_html(written):
    _, out = written
    rep = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert rep["conditions"] == CONDITIONS
    md = (out / "report.md").read_text(encoding="utf-8")
    section = md[md.index("## Test conditions") :]
    assert "| temperature\\_c | 23.0 |" in section and "A\\|B &lt;x&gt;" in section  # literal, no cell break
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Test conditions" in html and "A|B &lt;x&gt;" in html and "<x>" not in html


def test_the_batch_summary_has_the_testers_numbers_and_a_column_per_condition(written, tmp_path):
    result, _ = written
    other = dataclasses.replace(result, settings=FitSettings(conditions={"temperature_c": 40.0, "hardness": "45"}))
    rows = [summary_row("A", result), summary_row("B", other), summary_row("C", None, "bad file")]
    path = write_summary_csv(rows, tmp_path / "summary.csv")
    got = read(path)
    cols = list(got[0])
    assert cols[: len(SUMMARY_COLUMNS)] == list(SUMMARY_COLUMNS)
    assert cols[len(SUMMARY_COLUMNS) :] == [f"condition_{k}" for k in (*CONDITIONS, "hardness")]
    assert float(got[0]["resilience_percent"]) == pytest.approx(100 * result.joint.value("alpha0"))
    assert float(got[0]["restitution_stderr"]) == pytest.approx(result.joint.stderr("restitution"))
    assert (got[0]["condition_temperature_c"], got[1]["condition_temperature_c"]) == ("23.0", "40.0")
    assert got[0]["condition_hardness"] == "" and got[1]["condition_hardness"] == "45"
    assert got[2]["condition_operator"] == "" and got[2]["error"] == "bad file"
    md = render_summary_md(rows)
    assert "R [%]" in md and "condition\\_hardness" in md
