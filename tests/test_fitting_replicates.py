"""Replicates, talc checks, contradictory and missing drops, any ball (issue 18 items 2, 4, 5, 9).

Each warning code has its trigger campaign (tests/real_like.py) and a must-not-fire campaign of the same
shape (the case's null variant); the "not measured" forms of a drop (an empty rebound cell, a ``status``
column) are read distinct from 0 = stuck; the ball's material (density, hollow, shell) feeds the mass
check.  The fits use covariance intervals to keep the file fast.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import real_like as R

from reboundfit.campaign.read import as_sources, read_campaign
from reboundfit.diagnostics import InputError
from reboundfit.fitting.joint import fit_joint


def _read(case: R.RealLike, **kw):
    frames = [case.drops] + ([case.critical] if case.critical is not None else [])
    notes: list = []
    return read_campaign(as_sources(frames, case.case), warnings=notes, **kw), notes


def _fit(case: R.RealLike):
    c, notes = _read(case)
    opts = {k: v for k, v in case.fit_options.items() if k in ("young_modulus", "poisson")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_joint(c, intervals="covariance", compare_free_hc=False, **opts)
    return fit, notes


def _codes(fit, notes=()) -> list[str]:
    return [d.code for d in [*notes, *fit.warnings]]


def _csv(tmp_path, text: str, name: str = "drops.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ------------------------------------------------------------------------------- replicates (item 2)


def test_tennis_trend_is_caught_by_lack_of_fit_with_sigma_from_the_replicates():
    fit, _ = _fit(R.tennis_trend(seed=0))
    em = fit.error_model
    assert em["source"] == "replicates" and em["dof"] == 45  # 5 heights x (10 - 1)
    # sigma_rel from the within-height scatter (1.2-2.5 %), not the 3.4 % the residuals gave
    assert 0.008 < em["sigma_rel"]["value"] < 0.02
    lof = em["lack_of_fit"]
    assert lof["tested"] and lof["p"] < 1e-3 and lof["dof_lack_of_fit"] == 4 and lof["dof_pure_error"] == 45
    msgs = [d.message for d in fit.warnings if d.code == "model_inadequate"]
    assert any(m.startswith("lack-of-fit F test") and "on 4 and 45 dof" in m for m in msgs), msgs


def test_tennis_null_raises_no_lack_of_fit():
    fit, _ = _fit(R.tennis_trend(seed=0, **R.NULL_VARIANTS["2_tennis_trend"]))
    assert fit.error_model["source"] == "replicates"
    assert fit.error_model["lack_of_fit"]["p"] > 1e-3
    assert "model_inadequate" not in _codes(fit)


def test_without_replicates_the_report_says_the_adequacy_test_is_weaker():
    case = R.tennis_trend(seed=1, replicates=1, heights_mm=tuple(range(250, 660, 20)))
    fit, _ = _fit(case)
    assert fit.error_model["source"] == "residuals" and fit.error_model["dof"] is None
    assert fit.error_model["lack_of_fit"]["tested"] is False
    notes = [d.message for d in fit.warnings if d.code == "fit_note"]
    assert any("rests on the residual-trend tests only" in m for m in notes), notes


def test_held_sigma_is_not_replaced_by_the_replicates():
    c, _ = _read(R.tennis_trend(seed=0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_joint(c, intervals="covariance", compare_free_hc=False, sigma_rel=0.02)
    assert fit.error_model["source"] != "replicates"
    assert fit.error_model["sigma_rel"]["value"] == 0.02


def test_report_json_carries_the_error_model_source_and_the_warning():
    import reboundfit

    case = R.tennis_trend(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rep = reboundfit.fit(case.drops).to_dict()
    assert rep["error_model"]["source"] == "replicates" and rep["error_model"]["dof"] == 45
    assert any(w["code"] == "model_inadequate" and "lack-of-fit" in w["message"] for w in rep["warnings"])


# ----------------------------------------------------------------------------- talc checks (item 4)


def test_alpha0_rising_with_speed_is_flagged_and_its_null_is_not():
    fit, _ = _fit(R.alpha0_rising(seed=0))
    msg = [d.message for d in fit.warnings if d.code == "alpha0_rate_dependent"]
    assert len(msg) == 1 and "v^m with m = +" in msg[0]
    fit0, _ = _fit(R.alpha0_rising(seed=0, **R.NULL_VARIANTS["4_alpha0_rising"]))
    assert "alpha0_rate_dependent" not in _codes(fit0)


def test_three_balls_pooled_are_inconsistent_and_equal_balls_are_not():
    fit, _ = _fit(R.three_balls_pooled(seed=0))
    msg = [d.message for d in fit.warnings if d.code == "alpha0_inconsistent"]
    assert len(msg) == 1 and all(b in msg[0] for b in ("tennis 0.53", "golf 0.79", "superball 0.87")), msg
    fit0, _ = _fit(R.three_balls_pooled(seed=0, **R.NULL_VARIANTS["5_three_balls_pooled"]))
    assert "alpha0_inconsistent" not in _codes(fit0)


# ------------------------------------------------------------------ contradictory drops (item 5)


def test_stuck_and_bounced_names_the_rows_and_its_null_is_quiet():
    fit, _ = _fit(R.stuck_and_bounced(seed=0))
    msg = [d.message for d in fit.warnings if d.code == "stuck_and_bounced"]
    assert len(msg) == 1, msg
    assert "stuck (6_stuck_and_bounced DataFrame row 2)" in msg[0]
    assert "bounced (6_stuck_and_bounced DataFrame rows 1, 3)" in msg[0]
    fit0, _ = _fit(R.stuck_and_bounced(seed=0, stuck_row=None))
    assert "stuck_and_bounced" not in _codes(fit0)


def test_an_empty_rebound_cell_is_not_measured_not_stuck(tmp_path):
    p = _csv(
        tmp_path,
        "indenter,surface,drop_height_mm,rebound_height_mm\nball3,clean,100,4.4\nball3,clean,100,\nball3,clean,100,4.6\n",
    )
    notes: list = []
    c = read_campaign([p], warnings=notes)
    assert len(c.drops) == 2 and not c.drops.stuck.any()
    assert len(c.unread) == 1 and c.unread.status[0] == "not_measured" and c.unread.row[0] == 2
    assert any(d.code == "input_note" and "row 2: not measured" in d.message for d in notes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert "stuck_and_bounced" not in [d.code for d in fit_joint(c, intervals="covariance").warnings]


def test_a_status_column_reads_stuck_bounced_and_not_measured(tmp_path):
    p = _csv(
        tmp_path,
        "indenter,surface,drop_height_mm,rebound_height_mm,status\n"
        "ball3,clean,100,4.4,\n"
        "ball3,clean,100,,bounced\n"
        "ball3,clean,60,,stuck\n"
        "ball3,clean,60,0,Stuck\n"
        "ball3,clean,150,,not measured\n"
        "ball3,clean,150,10.1,bounced\n",
    )
    c = read_campaign([p])
    d = c.drops
    assert sorted(d.row.tolist()) == [1, 3, 4, 6]
    assert sorted(d.row[d.stuck].tolist()) == [3, 4]  # an empty cell with status stuck is 0
    assert dict(zip(c.unread.row.tolist(), c.unread.status.tolist(), strict=True)) == {2: "bounced", 5: "not_measured"}


def test_a_bounce_not_read_counts_against_a_stuck_drop(tmp_path):
    p = _csv(
        tmp_path,
        "indenter,surface,drop_height_mm,rebound_height_mm,status\n"
        "ball3,clean,100,0,\nball3,clean,100,,bounced\nball3,clean,140,9,\nball3,clean,200,20,\n",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_joint(read_campaign([p]), intervals="covariance")
    msg = [d.message for d in fit.warnings if d.code == "stuck_and_bounced"]
    assert len(msg) == 1 and "row 1" in msg[0] and "row 2" in msg[0]


@pytest.mark.parametrize(
    ("rebound", "status", "words"),
    [
        ("4.4", "stuck", "status stuck but the rebound height is 4.4"),
        ("0", "bounced", "status bounced but the rebound height is 0"),
        ("4.4", "not_measured", "status not_measured but a rebound height 4.4"),
        ("4.4", "missed", "unknown status 'missed'"),
    ],
)
def test_a_status_that_contradicts_its_cell_is_refused_naming_row_and_column(tmp_path, rebound, status, words):
    head = "indenter,surface,drop_height_mm,rebound_height_mm,status"
    p = _csv(tmp_path, f"{head}\nball3,clean,100,{rebound},{status}\n")
    with pytest.raises(InputError) as exc:
        read_campaign([p])
    assert words in str(exc.value) and exc.value.row == 1 and exc.value.column == "status", str(exc.value)


# ---------------------------------------------------------------------------------- any ball (item 9)


@pytest.mark.parametrize("declare", ["density", "hollow", "both"])
def test_a_declared_pingpong_ball_is_not_unit_suspect(declare):
    _, notes = _read(R.pingpong_hollow(seed=0, declare=declare))
    assert "unit_suspect" not in [d.code for d in notes]
    assert not any(d.code == "input_note" and "ignored column" in d.message for d in notes)


def test_an_undeclared_pingpong_ball_is_read_with_a_note_not_unit_suspect():
    _, notes = _read(R.pingpong_hollow(seed=0, declare=None))
    assert "unit_suspect" not in [d.code for d in notes]
    msg = [d.message for d in notes if d.code == "input_note" and "hollow or light ball" in d.message]
    assert len(msg) == 1 and "density_kg_m3" in msg[0] and "1/97.4 of steel" in msg[0], notes
    _, notes = _read(R.pingpong_hollow(seed=0, declare=None), ball_density=80.6)
    assert [d.code for d in notes] == ["duplicate_rows"]


def test_a_unit_slip_is_still_caught_with_a_declared_density_or_shell(tmp_path):
    head = "indenter,diameter_mm,mass_kg,surface,drop_height_mm,rebound_height_mm,"
    declared = (("density_kg_m3", "80.6"), ("density_g_cm3", "0.0806"), ("shell_thickness_mm", "0.4"), ("note", ""))
    for extra, cell in declared:
        ok = _csv(tmp_path, head + f"{extra}\npp,40,0.0027,talc,300,250,{cell}\n", "ok.csv")
        notes: list = []
        read_campaign([ok], warnings=notes)
        assert "unit_suspect" not in [d.code for d in notes], (extra, notes)
        slip = _csv(tmp_path, head + f"{extra}\npp,40,2.7,talc,300,250,{cell}\n", "slip.csv")  # grams under _kg
        notes = []
        read_campaign([slip], warnings=notes)
        assert [d.code for d in notes if d.code != "input_note"] == ["unit_suspect"], (extra, notes)


def test_ball_columns_must_agree_between_rows(tmp_path):
    p = _csv(
        tmp_path,
        "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm,hollow\n"
        "pp,40,2.7,talc,300,250,yes\npp,40,2.7,talc,200,170,no\n",
    )
    with pytest.raises(InputError) as exc:
        read_campaign([p])
    assert exc.value.row == 2 and exc.value.column == "hollow"
    with pytest.raises(InputError, match="ball_density"):
        read_campaign([p], ball_density=-1.0)


# ------------------------------------------------------------------- false alarms (seeded subset)


@pytest.mark.parametrize("seed", range(3))
def test_correct_model_campaigns_raise_none_of_the_new_codes(seed):
    new = {"model_inadequate", "alpha0_rate_dependent", "alpha0_inconsistent", "stuck_and_bounced", "unit_suspect"}
    for case in (
        R.paper_rubber_control(seed=seed),
        R.no_adhesion_control(seed=seed),
        R.three_balls_pooled(seed=seed, **R.NULL_VARIANTS["5_three_balls_pooled"]),
        R.pingpong_hollow(seed=seed, **R.NULL_VARIANTS["7_pingpong_hollow"]),
    ):
        fit, notes = _fit(case)
        assert not new & set(_codes(fit, notes)), (case.case, seed, [str(d) for d in fit.warnings])
        assert np.isfinite(fit.value("alpha0"))


def test_lack_of_fit_must_hold_at_sigma_abs_upper_limit_with_pairs():
    """Paper-rubber control seed 106 (pairs): the pure error's σ_abs (0.055 mm, true 0.3 mm) made the F test
    fire at p = 2e-5; at σ_abs's 95 % upper limit from the replicates p = 0.016, so no alarm, and a note."""
    fit, _ = _fit(R.paper_rubber_control(seed=106))
    assert not any(d.code == "model_inadequate" and "lack-of-fit" in d.message for d in fit.warnings)
    notes = [d.message for d in fit.warnings if d.code == "fit_note" and "upper limit from the replicates" in d.message]
    assert len(notes) == 1 and "not flagged" in notes[0]
    lof = fit.error_model["lack_of_fit"]
    assert lof is not None and lof["p"] > 1e-3


def test_rate_dependent_verdict_gets_the_student_t_nu_not_poissons_ratio(monkeypatch):
    """The refit with α0(v) used to receive ν = Poisson's ratio (one name for both in fit_joint)."""
    import reboundfit.fitting.joint as joint

    seen = {}

    def spy(fit, campaign, options, level):
        seen.update(options)
        return fit

    monkeypatch.setattr(joint, "rate_dependent_verdict", spy)
    c, _ = _read(R.alpha0_rising(seed=0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_joint(c, intervals="covariance", compare_free_hc=False, poisson=0.49, nu=4.0)
    assert any(d.code == "alpha0_rate_dependent" for d in fit.warnings)
    assert seen["nu"] == 4.0 and seen["poisson"] == 0.49
