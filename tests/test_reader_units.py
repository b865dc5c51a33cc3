"""Unit checks of the reader's critical heights and of ``reboundfit.predict``'s mass and diameter (issue 20 item 7).

A ``critical_height_m`` column holding mm values, and a kg mass or a metre diameter given to
``predict(mass_g=..., diameter_mm=...)``, each give one ``unit_suspect``; the false alarms are
counted on the sample, on every Table I indenter given as a custom one, and on the real-like
campaigns (tests/real_like.py, correct-model and defect variants, 20 seeds): 0 of each.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import reboundfit
from reboundfit.campaign.read import FrameSource, read_campaign
from reboundfit.catalog import CATALOG

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"
DROPS = (
    "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\nball3,,,talc,100,62\nball3,,,clean,200,70\n"
)


def _unit_warnings(tmp_path: Path, critical: str) -> list[str]:
    d, c = tmp_path / "d.csv", tmp_path / "c.csv"
    d.write_text(DROPS, encoding="utf-8")
    c.write_text(critical, encoding="utf-8")
    read_campaign([d, c], warnings=(w := []))
    return [x.message for x in w if x.code == "unit_suspect"]


@pytest.mark.parametrize(
    ("critical", "expected"),
    [
        # mm values under _m: 10.3 m and 33.6 m are under the 20 m drop-height bound, over any h_c
        ("indenter,critical_height_m\nball6,10.3\nball5,17\n", "every critical height is over 1 m"),
        ("indenter,critical_height_m\nball6,10.3\n", "were they written in mm or cm?"),
        ("indenter,critical_height_m\nball3,86.3\n", "over 20 m"),  # the drop-height bound still applies
        ("indenter,critical_height_mm\nball3,0.0863\n", "every critical height is under 5 mm"),  # m under _mm
        ("indenter,critical_height_m\nball3,0.0863\nball1,0.42\n", None),
        ("indenter,critical_height_mm\nball3,86.3\nball6,10.3\n", None),
        ("indenter,diameter_mm,mass_g,critical_height_m\nball1,,,0.42\ntiny,1,0.004,1.5\n", None),  # not every one
    ],
)
def test_critical_height_column_unit(tmp_path, critical, expected):
    got = _unit_warnings(tmp_path, critical)
    if expected is None:
        assert got == []
    else:
        assert len(got) == 1 and expected in got[0] and "critical_height" in got[0], got


def test_no_unit_false_alarm_on_the_sample_and_the_real_like_campaigns():
    import real_like

    read_campaign(sorted(SAMPLE.glob("*.csv")), warnings=(w := []))
    alarms, read = [x for x in w if x.code == "unit_suspect"], 1
    for seed in range(20):
        for name, make in real_like.CASES.items():
            for kw in ({}, real_like.NULL_VARIANTS.get(name, {})):
                case = make(seed=seed, **kw)
                if "unit_suspect" in case.expect:
                    continue
                src = [FrameSource("drops", case.drops)]
                if case.critical is not None:
                    src.append(FrameSource("critical", case.critical))
                notes: list = []
                read_campaign(src, warnings=notes)
                read += 1
                alarms += [x for x in notes if x.code == "unit_suspect" and "critical" in x.message]
    assert read > 300 and alarms == [], alarms


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"diameter_mm": 9.5, "mass_g": 0.0036}, "was mass_g given in kg"),  # 3.6 g typed in kg
        ({"diameter_mm": 4, "mass_g": 262}, "was mass_g given in mg"),
        ({"diameter_mm": 0.004, "mass_g": 0.262}, "was diameter_mm given in m or cm"),  # 4 mm typed in m
    ],
)
def test_predict_warns_of_a_mass_or_diameter_in_another_unit(kwargs, words):
    pred = reboundfit.predict(**kwargs)
    assert [d.code for d in pred.warnings] == ["unit_suspect"] and words in pred.warnings[0].message
    assert "predict()" in pred.warnings[0].message and "unit_suspect" in repr(pred)


def test_predict_no_unit_false_alarm_on_table_i():
    for ind in CATALOG.values():
        pred = reboundfit.predict(diameter_mm=ind.diameter * 1e3, mass_g=ind.mass * 1e3)
        assert pred.warnings == (), (ind.name, pred.warnings)
        assert reboundfit.predict(ball=3).warnings == ()
