"""Campaigns from scenes: the closed form, bounces, noise, critical heights, CSV schema, --out, --json."""

import json
from pathlib import Path

import numpy as np
import pytest

from reboundfit.campaign.data import write_critical_csv, write_drops_csv
from reboundfit.catalog import CATALOG
from reboundfit.equations import contact
from reboundfit.equations import impact as energy
from reboundfit.equations.heights import rebound_height
from reboundfit.equations.model import indenter_critical_height
from reboundfit.params import PAPER
from reboundfit.simulation import closed_form
from reboundfit.simulation import runner as simulate
from reboundfit.simulation.scene import load_scene, parse_scene

SCENES = Path(__file__).resolve().parents[1] / "sample_data" / "scenes"
RUBBER = {"young_modulus": 0.89e6, "poisson": 0.5, "alpha0": 0.625}
ADH = {"kw": 35.15, "k": 1440, "n": 0.55}


def scene(indenters, fidelity="energy-balance", effects=("bulk_loss", "adhesion"), **extra):
    data = {
        "rubber": dict(RUBBER),
        "adhesion": dict(ADH),
        "indenter": indenters,
        "simulation": {"fidelity": fidelity, "effects": list(effects), **extra.pop("simulation", {})},
    }
    data.update(extra)
    return parse_scene(data, "test-scene")


@pytest.fixture(scope="module")
def paper():
    return simulate.simulate_scene(load_scene(SCENES / "paper_campaign.toml"))


# --- energy-balance --------------------------------------------------------------------------


def test_energy_balance_is_the_papers_closed_form():
    hs = [20, 50, 84, 100, 300, 1000, 3000]
    s = scene(
        [
            {"name": "ball3", "surface": "clean", "drop_heights_mm": hs},
            {"name": "ball6", "surface": "talc", "drop_heights_mm": hs},
        ]
    )
    d = simulate.simulate_scene(s).drops
    h = np.array(hs) * 1e-3
    hc = indenter_critical_height(CATALOG["ball3"], PAPER)
    clean = d.surface == "clean"
    assert d.rebound_height[clean] == pytest.approx(rebound_height(h, hc, 0.625, 0.55), rel=1e-12, abs=1e-15)
    assert d.rebound_height[~clean] == pytest.approx(0.625 * h, rel=1e-14)
    assert list(d.stuck[clean]) == [x <= hc for x in h]
    for key, arr in d.energy.items():
        assert np.all(np.isfinite(arr)), key
    assert np.max(np.abs(d.energy["residual_J"] / d.energy["kinetic_in_J"])) < 1e-12
    # Eq 16 is the crack drag of a bounce.
    bounce = clean & ~d.stuck
    w = energy.drag_work(
        h[bounce[clean]], CATALOG["ball3"].mass, CATALOG["ball3"].radius, PAPER.elastic_constant, 0.625, 0.55, 35.15
    )
    assert d.energy["crack_drag_J"][bounce] == pytest.approx(w, rel=1e-12)


def test_energy_balance_exact_hertz_constant_raises_hc_by_19_percent():
    base = [{"name": "ball3", "surface": "clean", "drop_heights_mm": [100]}]
    crit = {"critical_heights": {}}
    paper = simulate.simulate_scene(scene(base, **crit)).critical
    exact = simulate.simulate_scene(scene(base, simulation={"hertz_constant": "exact"}, **crit)).critical
    ratio = exact.critical_height[0] / paper.critical_height[0]
    # h_c ∝ c^(10n/(6−3n)) (Eq 17): (3.29/2.868)^1.264 = 1.189.
    assert ratio == pytest.approx((3.29 / 2.8683) ** (5.5 / 4.35), rel=1e-3)


def test_energy_balance_talc_scene_never_touches_adhesion(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("adhesion computed for a talc scene")

    monkeypatch.setattr(contact, "crack_speed", boom)
    monkeypatch.setattr(energy, "drag_work", boom)
    monkeypatch.setattr(closed_form, "eq17_critical_height", boom)  # imported where used
    s = scene([{"name": "ball3", "surface": "talc", "drop_heights_mm": [10, 100]}])
    d = simulate.simulate_scene(s).drops
    assert d.rebound_height == pytest.approx([0.00625, 0.0625])
    s = scene([{"name": "ball3", "surface": "talc", "drop_heights_mm": [100]}], fidelity="dynamics")
    assert simulate.simulate_scene(s).drops.rebound_height[0] == pytest.approx(0.0625, rel=1e-7)


def test_1e5_closed_form_drops_in_one_pass():
    # Its speed is `rebound bench`'s to measure, not a timed test's.
    s = scene([{"name": "ball3", "surface": "clean", "sweep": {"from_mm": 1, "to_mm": 3000, "num": 100_000}}])
    d = simulate.simulate_scene(s).drops
    assert len(d) == 100_000 and d.stuck.any() and not d.stuck.all()


def test_bounces_repeat_until_stuck_or_limit():
    s = scene([{"name": "ball3", "surface": "talc", "drop_heights_mm": [1000]}], simulation={"bounces": 5})
    d = simulate.simulate_scene(s).drops
    assert list(d.bounce) == [1, 2, 3, 4, 5]
    assert d.drop_height == pytest.approx(1.0 * 0.625 ** np.arange(5))
    assert d.drop_height[1:] == pytest.approx(d.rebound_height[:-1])
    s = scene([{"name": "ball3", "surface": "clean", "drop_heights_mm": [2000, 90]}], simulation={"bounces": 50})
    d = simulate.simulate_scene(s).drops
    for rel in (0, 1):
        chain = d.release == rel
        assert d.stuck[chain][-1] and not d.stuck[chain][:-1].any()
    assert list(d.bounce[d.release == 1]) == [1, 2]


def test_dynamics_bounces_chain_matches_single_drops():
    from reboundfit.simulation import dynamics

    s = scene(
        [{"name": "ball3", "surface": "clean", "drop_heights_mm": [400]}],
        fidelity="dynamics",
        simulation={"bounces": 10, "rtol": 1e-8},
    )
    d = simulate.simulate_scene(s).drops
    assert d.stuck[-1] and len(d) >= 2
    model = simulate.drop_model(s, s.runs[0])
    again = dynamics.simulate_drop(model, d.drop_height[1])
    assert again.rebound_height == pytest.approx(d.rebound_height[1], rel=1e-12)


# --- noise -----------------------------------------------------------------------------------


def test_noise_is_the_documented_truncated_normal():
    s = scene(
        [{"name": "ball3", "surface": "talc", "drop_heights_mm": [100], "repeats": 20000}],
        noise={"rebound_abs_mm": 1.0, "rebound_rel": 0.03, "seed": 3},
    )
    d = simulate.simulate_scene(s).drops
    err = d.measured_rebound_height - d.rebound_height
    sigma = np.hypot(1e-3, 0.03 * 0.0625)
    assert abs(err.mean()) < 4 * sigma / np.sqrt(err.size)
    assert err.std() == pytest.approx(sigma, rel=0.03)
    assert np.all((d.measured_rebound_height > 0) & (d.measured_rebound_height < d.measured_drop_height))
    assert np.all(d.measured_drop_height == d.drop_height)  # release altitudes are exact


def test_noise_resolution_seed_and_stuck_rows():
    hs = [20, 40, 60, 100, 200, 500]
    base = [{"name": "ball3", "surface": "clean", "drop_heights_mm": hs, "repeats": 3}]
    noise = {"rebound_abs_mm": 1.0, "rebound_rel": 0.03, "resolution_mm": 0.1, "seed": 11}
    a = simulate.simulate_scene(scene(base, noise=noise)).drops
    b = simulate.simulate_scene(scene(base, noise=noise)).drops
    c = simulate.simulate_scene(scene(base, noise={**noise, "seed": 12})).drops
    assert np.array_equal(a.measured_rebound_height, b.measured_rebound_height)
    assert not np.array_equal(a.measured_rebound_height, c.measured_rebound_height)
    assert np.all(a.measured_rebound_height[a.stuck] == 0.0)
    live = a.measured_rebound_height[~a.stuck] * 1e4  # in units of 0.1 mm
    assert np.allclose(live, np.round(live)) and np.all(live >= 1)


def test_threshold_scatter_moves_the_sticking_height():
    s = scene(
        [{"name": "ball3", "surface": "clean", "drop_heights_mm": [84.0], "repeats": 2000}],
        noise={"threshold_rel": 0.03, "rebound_abs_mm": 0.1, "seed": 5},
    )
    d = simulate.simulate_scene(s).drops
    # h = 84.0 mm is 0.15 % below h_c = 84.13 mm: about half stick.
    assert 0.4 < d.stuck.mean() < 0.6


# --- the paper campaign and its CSVs --------------------------------------------------------------


def test_paper_campaign_is_paper_like(paper):
    d = paper.drops
    assert set(d.indenter[d.surface == "clean"]) == set(CATALOG)
    assert set(d.indenter[d.surface == "talc"]) == {"ball3", "ball6"}
    for name in CATALOG:
        m = (d.indenter == name) & (d.surface == "clean")
        assert d.stuck[m].any() and (~d.stuck[m]).any(), name  # below and above h_c
    assert np.all(d.measured_rebound_height <= d.measured_drop_height)
    c = paper.critical
    assert c.indenter == list(CATALOG) and c.method == "Eq 17"
    assert c.measured != c.critical_height


def test_csv_schema_and_fit_reader_round_trip(paper, tmp_path):
    write_drops_csv(tmp_path / "drops.csv", paper.drops)
    write_critical_csv(tmp_path / "critical_heights.csv", paper.critical)
    lines = (tmp_path / "drops.csv").read_text().splitlines()
    assert lines[0] == "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"
    assert all(len(row.split(",")) == 6 and all(row.split(",")) for row in lines[1:])  # sizes on every row
    assert not any(row.startswith("#") for row in lines)
    crit = (tmp_path / "critical_heights.csv").read_text().splitlines()
    assert crit[0] == "indenter,diameter_mm,mass_g,critical_height_mm" and len(crit) == 11
    campaign_io = pytest.importorskip("reboundfit.campaign.read")
    camp = campaign_io.read_campaign([tmp_path / "drops.csv", tmp_path / "critical_heights.csv"])
    assert len(camp.drops) == len(paper.drops)

    def rows(drops):
        return sorted(
            zip(
                drops.indenter,
                drops.surface,
                np.round(drops.drop_height, 12),
                np.round(drops.rebound_height, 12),
                strict=True,
            )
        )

    d = paper.drops
    assert rows(camp.drops) == sorted(
        zip(
            d.indenter,
            d.surface,
            np.round(d.measured_drop_height, 12),
            np.round(d.measured_rebound_height, 12),
            strict=True,
        )
    )
    assert rows(paper.to_campaign().drops) == rows(camp.drops)
    got = dict(zip(camp.critical.indenter, camp.critical.critical_height, strict=True))
    assert [got[n] for n in paper.critical.indenter] == pytest.approx(paper.critical.measured, rel=1e-9)
    for name, ind in camp.indenters.items():
        assert ind.diameter == pytest.approx(CATALOG[name].diameter) and ind.mass == pytest.approx(CATALOG[name].mass)


# --- dynamics campaigns ---------------------------------------------------------------------------


def test_dynamics_critical_heights_by_bisection_and_relative_heights():
    s = scene(
        [{"name": "ball6", "surface": "clean", "drop_heights_hc": [0.9, 1.1]}],
        fidelity="dynamics",
        critical_heights={"tolerance": 1e-5},
        simulation={"rtol": 1e-8},
    )
    r = simulate.simulate_scene(s)
    assert list(r.drops.stuck) == [True, False]
    c = r.critical
    assert c.method == "dynamics bisection"
    assert c.critical_height[0] / c.eq17[0] == pytest.approx(0.643, abs=0.01)
    assert r.drops.drop_height == pytest.approx(np.array([0.9, 1.1]) * c.critical_height[0])


def test_parallel_sweep_equals_serial(monkeypatch):
    monkeypatch.setattr(simulate, "PARALLEL_MIN_JOBS", 2)
    s = scene(
        [{"name": "ball3", "surface": "clean", "sweep": {"from_mm": 30, "to_mm": 600, "num": 6}}],
        fidelity="dynamics",
        simulation={"rtol": 1e-6, "method": "DOP853"},  # the pool serves solve_ivp methods
        noise={"rebound_abs_mm": 0.5, "seed": 1},
    )
    serial = simulate.simulate_scene(s, workers=1).drops
    seen = []

    def bar(items, length, label):
        seen.append((length, label))
        return items

    pooled = simulate.simulate_scene(s, workers=2, progress=bar).drops
    assert seen == [(6, "drops")]
    assert np.array_equal(serial.rebound_height, pooled.rebound_height)
    assert np.array_equal(serial.measured_rebound_height, pooled.measured_rebound_height)


def test_cli_json_has_the_issue_keys(run_rebound, monkeypatch, capsys):
    code, out, _ = run_rebound(["simulate", SCENES / "hertz_elastic.toml", "--json"])
    assert code == 0
    obj = json.loads(out)
    drop = obj["drops"][0]
    for key in (
        "indenter",
        "surface",
        "drop_height_m",
        "rebound_height_m",
        "stuck",
        "contact_time_s",
        "max_penetration_m",
        "max_contact_radius_m",
    ):
        assert key in drop
    assert set(drop["energy"]) >= {
        "kinetic_in_J",
        "kinetic_out_J",
        "bulk_loss_J",
        "crack_drag_J",
        "interface_work_J",
        "residual_J",
    }
    assert drop["rebound_height_m"] == pytest.approx(drop["drop_height_m"], rel=1e-8)


def test_cli_out_single_drop_writes_time_series_and_plot(run_rebound, tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    code, text, err = run_rebound(["simulate", SCENES / "single_drop_dynamics.toml", "--out", out, "--no-progress"])
    assert code == 0, err
    names = {p.name for p in out.iterdir()}
    assert {"drops.csv", "timeseries.csv", "timeseries.png", "timeseries.svg", "scene.toml"} <= names
    ts = (out / "timeseries.csv").read_text().splitlines()
    assert ts[0].startswith("phase,time_s,penetration_m,contact_radius_m,force_N,kinetic_J")
    phases = {row.split(",")[0] for row in ts[1:]}
    assert phases == {"loading", "pinned", "receding"}
    assert "wrote" in text
    # A non-empty --out is refused without --force (before simulating), replaced with it.
    code, _, err = run_rebound(["simulate", SCENES / "hertz_elastic.toml", "--out", out])
    assert code == 2 and "--force" in err and len(err.strip().splitlines()) == 1
    code, _, _ = run_rebound(["simulate", SCENES / "hertz_elastic.toml", "--out", out, "--force"])
    assert code == 0 and not (out / "timeseries.csv").exists()


def test_simulation_json_is_columnar_and_round_trips(paper, tmp_path):
    from reboundfit.run.simulate import write_simulation

    names = write_simulation(paper, tmp_path, SCENES / "paper_campaign.toml", plots=False)
    assert names == ["drops.csv", "critical_heights.csv", "scene.toml", "simulation.json"]
    obj = json.loads((tmp_path / "simulation.json").read_text(encoding="utf-8"))
    d = paper.drops
    cols, energy = obj["drops"]["columns"], obj["drops"]["energy"]
    assert obj["format"] == 2 and obj["drops"]["count"] == len(d)
    assert cols["indenter"] == [str(x) for x in d.indenter]
    assert cols["stuck"] == [bool(x) for x in d.stuck]
    assert np.allclose(cols["rebound_height_m"], d.rebound_height, rtol=1e-11, atol=0)
    assert np.allclose(energy["kinetic_in_J"], d.energy["kinetic_in_J"], rtol=1e-11, atol=0)
    assert obj["indenters"]["ball6"] == {"diameter_m": 0.01, "mass_kg": 0.004077}
    assert [c["indenter"] for c in obj["critical_heights"]] == paper.critical.indenter


def test_simulation_json_nan_is_null_and_sample_is_what_simulate_writes(run_rebound, tmp_path, monkeypatch, capsys):
    s = scene([{"name": "ball3", "surface": "clean", "drop_heights_mm": [30, 300]}], fidelity="dynamics")
    from reboundfit.run.simulate import simulation_json

    obj = json.loads(simulation_json(simulate.simulate_scene(s)))
    assert obj["drops"]["columns"]["contact_time_s"][0] is None  # stuck
    assert obj["drops"]["columns"]["contact_time_s"][1] > 0
    sample = SCENES.parent / "synthetic_paper_campaign"
    out = tmp_path / "campaign"
    monkeypatch.chdir(SCENES.parents[1])
    code, _, err = run_rebound(["simulate", "sample_data/scenes/paper_campaign.toml", "--out", out, "--no-progress"])
    assert code == 0, err
    for name in ("drops.csv", "critical_heights.csv", "simulation.json"):
        assert (out / name).read_bytes() == (sample / name).read_bytes(), name


def test_air_drag_per_run_energy_balance_matches_dynamics_flight():
    # One run with air drag, one without, in the same energy-balance scene: no NaN leaks between them.
    runs = [
        {"name": "ball3", "surface": "talc", "drop_heights_mm": [2000], "effects": ["bulk_loss", "air_drag"]},
        {"name": "ball3", "surface": "talc", "drop_heights_mm": [2000], "effects": ["bulk_loss"]},
    ]
    air = {"air_drag": {"density": 1.204, "drag_coefficient": 0.47}}
    eb = simulate.simulate_scene(scene(runs, **air)).drops
    assert eb.rebound_height[1] == pytest.approx(0.625 * 2.0, rel=1e-14)
    assert eb.rebound_height[0] < 0.99 * eb.rebound_height[1]
    assert eb.energy["air_drag_J"][0] > 0 and eb.energy["air_drag_J"][1] == 0.0
    dyn = simulate.simulate_scene(scene(runs, fidelity="dynamics", simulation={"rtol": 1e-10}, **air)).drops
    assert dyn.rebound_height == pytest.approx(eb.rebound_height, rel=1e-8)
    assert dyn.energy["air_drag_J"] == pytest.approx(eb.energy["air_drag_J"], rel=1e-6)
