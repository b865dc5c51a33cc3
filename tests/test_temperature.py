"""Temperature series through the WLF shift (issue 23): the identities, the scene, the fit and predict."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import temperature_series as ts
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from reboundfit.diagnostics import InputError
from reboundfit.equations.viscoelastic import (
    C1_UNIVERSAL,
    C2_UNIVERSAL,
    celsius_to_kelvin,
    constants_at,
    kw_at,
    log10_shift,
)

T_G = st.floats(150.0, 300.0)
OFFSET = st.floats(0.0, 100.0)  # T − T_g within the WLF range


@settings(max_examples=60, deadline=None)
@given(T_G, OFFSET, OFFSET)
def test_universal_constants_move_to_any_reference_without_changing_the_shift(t_g, d_ref, d):
    """a_T(T) relative to T_ref is the same from T_g's constants and from the converted ones."""
    t_ref, t = t_g + d_ref, t_g + d
    c1, c2 = constants_at(t_ref, t_g)
    direct = log10_shift(t, t_g, C1_UNIVERSAL, C2_UNIVERSAL) - log10_shift(t_ref, t_g, C1_UNIVERSAL, C2_UNIVERSAL)
    assert log10_shift(t, t_ref, c1, c2) == pytest.approx(direct, abs=1e-9)
    assert c1 * c2 == pytest.approx(C1_UNIVERSAL * C2_UNIVERSAL)  # C1·C2 is invariant


@settings(max_examples=60, deadline=None)
@given(st.floats(200.0, 400.0), st.floats(0.5, 40.0), st.floats(40.0, 300.0), st.floats(0.1, 1.5), OFFSET)
def test_shift_is_one_at_the_reference_and_kw_follows_a_t_to_the_n(t_ref, c1, c2, n, d):
    """a_T(T_ref) = 1; ⟨k·w⟩(T) = ⟨k·w⟩_ref·a_Tⁿ, and re-referencing at T₁ gives the same ⟨k·w⟩(T)."""
    assert log10_shift(t_ref, t_ref, c1, c2) == 0.0
    assert kw_at(t_ref, 35.0, n, t_ref, c1, c2) == pytest.approx(35.0)
    t = t_ref + d - 30.0
    a = 10.0 ** log10_shift(t, t_ref, c1, c2)
    assert kw_at(t, 35.0, n, t_ref, c1, c2) == pytest.approx(35.0 * a**n, rel=1e-12)
    t1 = t_ref + 10.0  # the same curve written from another reference: C2' = C2 + 10, C1' = C1·C2/C2'
    kw1 = kw_at(t1, 35.0, n, t_ref, c1, c2)
    assert kw_at(t, kw1, n, t1, c1 * c2 / (c2 + 10.0), c2 + 10.0) == pytest.approx(kw_at(t, 35.0, n, t_ref, c1, c2))


def test_beyond_the_wlf_pole_is_refused():
    with pytest.raises(Exception, match="WLF pole"):
        log10_shift(200.0, 300.0, 17.44, 51.6)


SCENE = """
[rubber]
young_modulus = 0.89e6
poisson = 0.5
alpha0 = 0.6
temperature_c = {t}
[adhesion]
kw = 35.15
k = 1440
n = 0.55
[wlf]
t_ref_c = 30
tg_c = -68
[simulation]
effects = ["bulk_loss", "adhesion"]
[noise]
rebound_abs_mm = 1.0
rebound_rel = 0.03
seed = {seed}
[[indenter]]
name = "ball4"
surface = "talc"
drop_heights_mm = [20, 50, 100, 200, 500]
[[indenter]]
name = ["ball2", "ball4", "ball6"]
surface = "clean"
drop_heights_hc = [0.6, 0.8, 1.5, 2, 3, 5, 8, 12, 20]
[critical_heights]
rel = 0.03
"""


def test_a_scene_at_a_temperature_shifts_k_by_a_t_to_the_n():
    import tomllib

    from reboundfit.simulation.scene import parse_scene

    sc = parse_scene(tomllib.loads(SCENE.format(t=10, seed=1)))
    c1, c2 = constants_at(celsius_to_kelvin(30.0), celsius_to_kelvin(-68.0))
    assert sc.rubber.temperature == pytest.approx(283.15)
    assert sc.adhesion.kw == pytest.approx(kw_at(283.15, 35.15, 0.55, 303.15, c1, c2))
    assert sc.adhesion.w == pytest.approx(35.15 / 1440)  # w independent of T
    bad = SCENE.format(t=10, seed=1).replace("[wlf]\nt_ref_c = 30\ntg_c = -68\n", "")
    with pytest.raises(InputError, match=r"wlf"):
        parse_scene(tomllib.loads(bad))


def _cli(args):
    from reboundfit.cli.app import app, register_commands

    register_commands(["fit", "simulate", "predict"])
    return CliRunner().invoke(app, [str(a) for a in args])


def test_simulated_series_round_trips_through_fit_and_predict(tmp_path):
    """rebound simulate at four temperatures, then fit --temperature-series; predict inside, refuse outside."""
    folders = []
    for i, t in enumerate((15, 25, 35, 45)):
        scene = tmp_path / f"s{t}.toml"
        scene.write_text(SCENE.format(t=t, seed=100 + i).replace("alpha0 = 0.6", f"alpha0 = {0.58 + 0.04 * i}"))
        r = _cli(["simulate", scene, "--out", tmp_path / f"T{t}", "-q"])
        assert r.exit_code == 0, r.output
        (tmp_path / f"T{t}" / "scene.toml").unlink(missing_ok=True)
        folders.append(tmp_path / f"T{t}")
    out = tmp_path / "series"
    r = _cli(["fit", *folders, "--temperature-series", "--t-ref-c", "30", "--wlf-tg-c", "-68", "-o", out, "--no-plots"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    s = rep["temperature_series"]
    for key in ("n", "kw_ref", "c1", "c2", "t_ref_c"):
        assert set(s["parameters"][key]) >= {"value", "stderr", "ci_low", "ci_high"}
    n, kw = s["parameters"]["n"], s["parameters"]["kw_ref"]
    assert n["ci_low"] <= 0.55 <= n["ci_high"] and kw["ci_low"] <= 35.15 <= kw["ci_high"]
    assert s["parameters"]["c1"]["stderr"] is None and s["parameters"]["c1"]["reason"].startswith("held")
    assert [a["temperature_c"] for a in s["alpha0"]] == [15, 25, 35, 45]
    assert "provenance" in s and rep["warnings"] == s["warnings"]
    assert "temperature_inconsistent" not in [w["code"] for w in rep["warnings"]]
    r = _cli(["predict", "--params", out / "report.json", "--temperature-c", "20", "--ball", "4", "--json"])
    assert r.exit_code == 0, r.output
    lo, hi = json.loads(r.stdout)["critical_height_interval_m"]
    assert lo < hi
    r = _cli(["predict", "--params", out / "report.json", "--temperature-c", "60", "--ball", "4"])
    assert r.exit_code == 2 and "--extrapolate" in r.output and "Traceback" not in r.output
    r = _cli(["predict", "--params", out / "report.json", "--temperature-c", "60", "--ball", "4", "--extrapolate"])
    assert r.exit_code == 2 and "not extrapolated" in r.output
    args = ["predict", "--params", out / "report.json", "--temperature-c", "60", "--ball", "4", "--extrapolate"]
    r = _cli([*args, "--alpha0", "0.7"])
    assert r.exit_code == 0 and "extrapolated" in r.output


def test_a_series_without_temperatures_names_the_folder(tmp_path):
    folders = ts.write_series(tmp_path, ts.series(0)[:2])
    (folders[1] / "fit.toml").unlink()
    r = _cli(["fit", *folders, "--temperature-series", "-o", tmp_path / "o"])
    assert r.exit_code == 2 and "temperature_c" in r.output and folders[1].name in r.output


def test_a_broken_temperature_is_named_and_correct_series_are_not_flagged():
    """temperature_inconsistent names the 25 °C point whose ⟨k·w⟩ is ×1.6; the correct seeds raise nothing."""
    from reboundfit.fitting.temperature import fit_temperature_series

    tr = ts.truth()
    kw = {"t_ref": celsius_to_kelvin(ts.T_REF_C), "c1": tr["c1"], "c2": tr["c2"]}
    bad = fit_temperature_series(ts.series(7, kw_factor={1: 1.6}), **kw)
    msgs = [d.message for d in bad.log if d.code == "temperature_inconsistent"]
    assert len(msgs) == 1 and msgs[0].startswith("T = 25 °C")
    hits = 0
    z2: list[float] = []
    for seed in range(4):
        fit = fit_temperature_series(ts.series(seed), **kw)
        assert "temperature_inconsistent" not in fit.log.codes()
        pairs = [(fit.parameters[nm], tr[nm]) for nm in ("n", "kw_ref")] + list(zip(fit.alpha0, ts.ALPHA0, strict=True))
        z2 += [((p.value - x) / p.stderr) ** 2 for p, x in pairs]
        hits += sum(p.ci_low <= x <= p.ci_high for p, x in pairs)
    assert hits / len(z2) >= 0.9  # measured: 24 of 24, mean z² 1.02
    assert 0.4 <= np.mean(z2) <= 1.8
    assert math.isfinite(bad.chi2) and np.all(np.isfinite(bad.covariance))
