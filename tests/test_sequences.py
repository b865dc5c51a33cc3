"""Bounce sequences and acoustic impact times: readers, round trips, the drag relation, the fit's coverage."""

from __future__ import annotations

import math

import numpy as np
import pytest

import reboundfit
from reboundfit.campaign.sequence import (
    PHYPHOX_TIME_COLUMNS,
    apex_from_flight_time,
    drag_parameter,
    flight_time,
    read_phyphox,
    read_sequences,
    write_sequences,
)
from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import InputError
from reboundfit.equations.heights import rebound_height
from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting.sequence import fit_sequences
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import synthetic_sequences

G = 9.80665
HEADER = "indenter,diameter_mm,mass_g,surface,release,bounce,apex_height_mm\n"


def test_sequence_round_trip(tmp_path):
    seq = synthetic_sequences(seed=3)
    path = tmp_path / "seq.csv"
    write_sequences(seq, path)
    back = read_sequences(path)
    assert len(back) == len(seq)
    got = {(i, r): a for i, r, a in zip(back.indenter, back.release, back.apex, strict=True)}
    for i, r, a in zip(seq.indenter, seq.release, seq.apex, strict=True):
        np.testing.assert_allclose(got[(i, r)], a, rtol=1e-12)
    assert back.ends_stuck.sum() == seq.ends_stuck.sum() > 0
    with pytest.raises(FileExistsError):
        write_sequences(seq, path)  # never overwritten


def test_pairs_carry_the_sticking_into_the_drops(tmp_path):
    seq = synthetic_sequences(seed=4)
    camp = seq.to_campaign()
    assert len(camp.drops) == sum(len(a) - 1 for a in seq.apex)
    assert int(camp.drops.stuck.sum()) == int(seq.ends_stuck.sum())
    hc = {nm: indenter_critical_height(CATALOG[nm], PAPER) for nm in seq.indenters}
    clean = synthetic_sequences(seed=4, sigma_r=1e-5, sigma_b=0.0)
    for nm, (above, below) in clean.brackets().items():
        assert above < hc[nm] < below  # a clean sequence that ends by sticking brackets h_c


@pytest.mark.parametrize(
    ("rows", "message", "row"),
    [
        ("b,10,4.1,clean,1,0,100\nb,10,4.1,clean,1,1,0\nb,10,4.1,clean,1,2,10\n", "follows a 0", 3),
        ("b,10,4.1,clean,1,0,100\nb,10,4.1,clean,1,2,50\n", "bounce 2 where 1", 2),
        ("b,10,4.1,clean,1,0,100\nb,10,4.1,clean,1,1,150\n", "higher than apex 0", 2),
        ("b,10,4.1,clean,1,0,100\nb,10,4.1,clean,1,x,50\n", "whole number", 2),
        ("b,10,4.1,sticky,1,0,100\n", "unknown surface", 1),
    ],
)
def test_bad_sequence_rows_are_named(tmp_path, rows, message, row):
    path = tmp_path / "bad.csv"
    path.write_text(HEADER + rows)
    with pytest.raises(InputError, match=message) as err:
        read_sequences(path)
    assert f"row {row}" in str(err.value)


def test_acoustic_round_trip(tmp_path):
    apex = np.array([0.30, 0.17, 0.095, 0.052])  # after impacts 1, 2, 3
    t = np.concatenate([[0.8], 0.8 + np.cumsum(flight_time(apex[1:]))])
    lines = ["indenter,surface,release,drop_height_mm,impact,impact_time_s"]
    lines += [f"ball3,clean,r1,300,{k + 1},{float(tk)!r}" for k, tk in enumerate(t)]
    path = tmp_path / "acoustic.csv"
    path.write_text("\n".join(lines) + "\n")
    seq = read_sequences(path)
    assert seq.kind == "acoustic" and len(seq) == 1
    np.testing.assert_allclose(seq.apex[0], apex, rtol=1e-12)
    T = np.diff(t)
    np.testing.assert_allclose(seq.dh_dt[0][1:], G * T / 4, rtol=1e-12)  # σ_H = g·T·σ_T/4
    with pytest.raises(InputError, match="applies to acoustic"):
        write_sequences(synthetic_sequences(seed=0), tmp_path / "v.csv")
        read_sequences(tmp_path / "v.csv", air_drag=0.47)


def test_phyphox_export(tmp_path):
    times = [0.512, 0.986, 1.342, 1.610, 0.0, 0.0]  # two impacts not detected: phyphox writes 0
    cells = []
    for k, c in enumerate(PHYPHOX_TIME_COLUMNS):
        cells += [f'"{c}"', f'"Height {k} (m)"'] + ([f'"Energy {k}"'] if k else [])
    values = []
    for k, tk in enumerate(times):
        values += [repr(tk), "0.1"] + (["1"] if k else [])
    path = tmp_path / "Energy.csv"
    path.write_text(",".join(cells) + "\n" + ",".join(values) + "\n")
    seq = read_phyphox(path, indenter=CATALOG["ball3"], surface="clean", drop_height=0.35)
    np.testing.assert_allclose(seq.apex[0][1:], G * np.diff(times[:4]) ** 2 / 8, rtol=1e-12)
    assert seq.apex[0][0] == 0.35 and len(seq.apex[0]) == 4


def test_drag_relation_against_the_equation_of_motion():
    from scipy.integrate import solve_ivp

    kappa = drag_parameter(0.040, 0.0027, 0.47)  # a table-tennis ball
    v0 = 4.0

    def rhs(_t, s):
        return [s[1], -G - kappa * s[1] * abs(s[1])]

    def land(_t, s):
        return s[0]

    land.terminal, land.direction = True, -1
    sol = solve_ivp(rhs, (0, 5), [0.0, v0], events=land, rtol=1e-11, atol=1e-13, dense_output=True, max_step=1e-3)
    T = float(sol.t_events[0][0])
    apex = float(np.max(sol.sol(np.linspace(0, T, 20001))[0]))
    assert math.isclose(flight_time(np.array([apex]), G, kappa)[0], T, rel_tol=1e-6)
    h, _ = apex_from_flight_time(np.array([T]), G, kappa)
    assert math.isclose(h[0], apex, rel_tol=1e-6)
    assert not math.isclose(h[0], G * T * T / 8, rel_tol=1e-6)  # the correction is there, if small


@pytest.mark.parametrize("seed", [11, 12])
def test_fit_holds_the_truth_with_both_noises(seed):
    seq = synthetic_sequences(sigma_b=0.02, sigma_r=1e-3, seed=seed)
    fit = fit_sequences(seq)
    for name, true in (("alpha0", PAPER.alpha0), ("n", PAPER.n), ("kw", PAPER.kw)):
        p = fit.parameters[name]
        z = (math.log(p.value) - math.log(true)) / (p.stderr / p.value) if name == "kw" else (p.value - true) / p.stderr
        assert abs(z) < 3.5, (name, p)
    assert fit.parameters["sigma_b"].value is not None and fit.parameters["sigma_r"].value is not None


def test_talc_only_leaves_n_and_kw_null(tmp_path):
    path = tmp_path / "talc.csv"
    rows = [f"ball3,,,talc,{r},{k},{400 * 0.62**k * (1 + 0.01 * r):.3f}" for r in range(3) for k in range(5)]
    path.write_text(HEADER + "\n".join(rows) + "\n")
    fit = fit_sequences(read_sequences(path))
    assert fit.parameters["n"].value is None and "no clean" in fit.parameters["n"].note
    assert fit.parameters["kw"].value is None
    assert abs(fit.parameters["alpha0"].value - 0.62) < 0.02


def test_rebound_fit_on_a_sequence_file(tmp_path):
    from typer.testing import CliRunner

    from reboundfit.cli.app import register_commands

    app = register_commands()
    path = tmp_path / "seq.csv"
    write_sequences(synthetic_sequences(seed=5), path)
    out = tmp_path / "rep"
    res = CliRunner().invoke(app, ["fit", str(path), "--out", str(out), "--no-plots", "--quiet"])
    assert res.exit_code == 0, res.output
    import json

    rep = json.loads((out / "report.json").read_text())
    eiv = rep["sequence_fit"]["errors_in_variables"]
    assert eiv["method"] == "errors in variables" and rep["sequence_fit"]["naive_pairs"]["method"] == "naive pairs"
    assert abs(eiv["parameters"]["alpha0"]["value"] - PAPER.alpha0) < 5 * eiv["parameters"]["alpha0"]["stderr"]
    assert rep["data"]  # the standard report, of the pairs
    assert "## Bounce sequences" in (out / "report.md").read_text()


def test_rebound_fit_refuses_a_bad_sequence_file_in_one_line(tmp_path):
    from typer.testing import CliRunner

    from reboundfit.cli.app import register_commands

    app = register_commands()
    path = tmp_path / "bad.csv"
    path.write_text(HEADER + "b,10,4.1,clean,1,0,100\nb,10,4.1,clean,1,1,0\nb,10,4.1,clean,1,2,10\n")
    res = CliRunner().invoke(app, ["fit", str(path), "--out", str(tmp_path / "rep"), "--no-plots"])
    assert res.exit_code == 2
    assert "row 3" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "rep").exists()


def _acoustic_campaign(path, seed: int, sigma_time: float = 7e-4, sigma_b: float = 0.02) -> None:
    """Impact times of simulated bounces (ball2, ball3, ball5), each impact time read with error σ [s]."""
    rng = np.random.default_rng(seed)
    lines = ["indenter,surface,release,drop_height_mm,impact,impact_time_s"]
    for name in ("ball2", "ball3", "ball5"):
        hc = indenter_critical_height(CATALOG[name], PAPER)
        for j, factor in enumerate((2.0, 4.0, 8.0, 15.0, 30.0)):
            h0 = min(factor * hc, 2.0)
            apex, h = [], h0
            while h > hc and len(apex) < 8:
                h = float(rebound_height(h, hc, PAPER.alpha0, PAPER.n)) * (1 + sigma_b * rng.standard_normal())
                apex.append(h)
            times = np.concatenate([[0.5], 0.5 + np.cumsum(flight_time(np.array(apex)))])
            times += sigma_time * rng.standard_normal(times.size)
            lines += [f"{name},clean,{j},{h0 * 1e3!r},{k + 1},{float(t)!r}" for k, t in enumerate(times)]
    path.write_text("\n".join(lines) + "\n")


def test_acoustic_fit_through_the_api(tmp_path):
    path = tmp_path / "acoustic.csv"
    _acoustic_campaign(path, seed=21)
    result = reboundfit.fit(str(path))
    fit = result.sequence
    assert fit.method == "errors in variables" and result.sequence_naive is not None
    for name, true in (("alpha0", PAPER.alpha0), ("n", PAPER.n)):
        p = fit.parameters[name]
        assert abs(p.value - true) < 3.5 * p.stderr, (name, p)
    kw = fit.parameters["kw"]
    assert abs(math.log(kw.value / PAPER.kw)) < 3.5 * kw.stderr / kw.value
    st = fit.parameters["sigma_t"]  # σ of a flight time: √2 × that of an impact time
    assert st.value is None or st.low < math.sqrt(2) * 7e-4 < st.high or "bound" in st.note
    assert all(b[0] is None for b in fit.brackets.values())  # impact times say nothing of sticking
