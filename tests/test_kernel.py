"""simulation.kernel: the fit's drops at once, numpy and numba paths; the sample's dynamics fit pinned."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from reboundfit import catalog
from reboundfit.params import PAPER
from reboundfit.simulation import dynamics, kernel

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "sample_data" / "synthetic_paper_campaign"


def _drops(count: int, seed: int, rayleigh: float | None = None):
    """Mixed drops: every indenter, talc (every fifth) and adhesive, n and w spread, h from 5 mm to 1 m."""
    rng = np.random.default_rng(seed)
    names = list(catalog.CATALOG)
    models, heights = [], []
    for i in range(count):
        ind = catalog.CATALOG[names[i % len(names)]]
        adh = (PAPER.w * rng.uniform(0.7, 1.3), PAPER.k, rng.uniform(0.3, 0.9)) if i % 5 else None
        a0 = rng.uniform(0.5, 0.8)
        models.append(
            dynamics.DropModel(ind.mass, ind.radius, PAPER.elastic_constant, a0, adh, rayleigh=rayleigh, rtol=1e-6)
        )
        heights.append(float(np.exp(rng.uniform(np.log(0.005), np.log(1.0)))))
    return models, heights


@pytest.fixture
def numpy_path(monkeypatch):
    monkeypatch.setattr(kernel, "_KERNEL", None)


@pytest.mark.parametrize("rayleigh", [None, 30.0])
def test_numpy_path_gives_the_rebound_heights_of_simulate_drops(numpy_path, rayleigh):
    models, heights = _drops(120, 1, rayleigh)
    h, sep = kernel.outcomes(models, heights)
    ref = dynamics.simulate_drops(models, heights)
    assert kernel.backend() == "numpy"
    assert sep.tolist() == [not d.stuck for d in ref]
    assert 0 < sep.sum() < len(sep)  # both outcomes occur
    np.testing.assert_allclose(h, [d.rebound_height for d in ref], rtol=1e-12, atol=0.0)


def test_compiled_path_agrees_with_the_numpy_path_to_1e9(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv(kernel.KERNEL_ENV, "auto")
    monkeypatch.setattr(kernel, "_KERNEL", False)
    models, heights = _drops(200, 2)
    fast_h, fast_sep = kernel.outcomes(models, heights, compiled=True)
    assert kernel.backend() == "numba"
    slow_h, slow_sep = kernel.outcomes(models, heights)
    assert fast_sep.tolist() == slow_sep.tolist()
    assert np.max(np.abs(fast_h - slow_h) / np.asarray(heights)) <= 1e-9
    # the full state at the end of each receding contact (x, y, α, s, D_drag, D_interface)
    starts = np.array([[0.9, -0.5, 1.0, 1.5, 0.0, 0.0]] * 3).T
    p = np.array([[w, 0.1, np.log(w) + 7.0, 1.8, np.inf, -0.4, 0.0, 1.2, 0.0] for w in (0.01, 0.05, 0.2)]).T
    fast = kernel._compiled_integrate(kernel.ct._receding_field, starts, p, kernel.ct._RECEDING_END, 2.5e-7, 2.5e-7)
    slow = kernel.ct.integrate(kernel.ct._receding_field, starts, p, kernel.ct._RECEDING_END, 2.5e-7, 2.5e-7)
    assert fast.event.tolist() == slow.event.tolist()
    np.testing.assert_allclose(fast.y, slow.y, rtol=0.0, atol=1e-9)


def test_kernel_refuses_a_bad_model_naming_the_parameter(numpy_path):
    ind = catalog.CATALOG["ball3"]
    bad = dynamics.DropModel(ind.mass, -ind.radius, PAPER.elastic_constant, 0.6, (PAPER.w, PAPER.k, PAPER.n))
    with pytest.raises(dynamics.DomainError, match="radius"):
        kernel.outcomes([bad], [0.1])


def test_models_the_kernel_cannot_take_go_through_simulate_drops():
    ind = catalog.CATALOG["ball3"]
    adh = (PAPER.w, PAPER.k, PAPER.n)
    heavy = dynamics.DropModel(ind.mass, ind.radius, PAPER.elastic_constant, 0.6, adh, gravity_in_contact=True)
    plain = dynamics.DropModel(ind.mass, ind.radius, PAPER.elastic_constant, 0.6, adh)
    assert kernel.qualifies(plain) and not kernel.qualifies(heavy)
    a, b = dynamics.critical_heights([heavy, plain], 1e-4)
    assert a.critical_height != b.critical_height  # the weight in contact was simulated


def test_warm_spacing_finds_the_same_critical_height():
    ind = catalog.CATALOG["ball4"]
    m = dynamics.DropModel(ind.mass, ind.radius, PAPER.elastic_constant, 0.6, (PAPER.w, PAPER.k, PAPER.n), rtol=1e-6)
    cold = dynamics.critical_heights([m], 1e-6)[0]
    warm = dynamics.critical_heights([m], 1e-6, [cold.critical_height * 1.004], 2.0 ** (1 / 256))[0]
    far = dynamics.critical_heights([m], 1e-6, [cold.critical_height * 3.0], 2.0 ** (1 / 256))[0]
    assert warm.evaluations < cold.evaluations
    for s in (warm, far):
        assert s.low <= cold.high and cold.low <= s.high  # the brackets overlap: the same h_c to 1e-6
    with pytest.raises(dynamics.DomainError, match="spacing"):
        dynamics.critical_heights([m], 1e-6, None, 1.0)


def test_sample_dynamics_fit_is_pinned_at_the_printed_precision():
    """The numbers ``rebound fit --model dynamics`` printed on the sample before the kernel (report.json of
    commit 582c8df at its report's precision); either path must reproduce them."""
    import reboundfit
    from reboundfit.report.terminal import format_summary

    r = reboundfit.fit(str(CAMPAIGN / "drops.csv"), str(CAMPAIGN / "critical_heights.csv"), model="dynamics")
    line = next(x for x in format_summary(r).splitlines() if x.startswith("dynamics fit:"))
    line = re.sub(r"\(\d+ evaluations, [\d.]+ s\)", "", line).strip()
    printed = "α0 = 0.6697 ± 0.0025, n = 0.3962 ± 0.0040, ⟨k·w⟩ = 40.41 ± 0.15; AIC 1738 vs closed form 206.5"
    assert line == f"dynamics fit: {printed}"
    hc = {k: f"{v * 1e3:.4g}" for k, v in r.dynamics.critical_heights.items()}
    assert hc == {
        "ball1": "310.6",
        "ball2": "132.7",
        "ball3": "74.35",
        "ball4": "32.44",
        "ball5": "17.66",
        "ball6": "11.14",
        "projectile1": "133.6",
        "projectile2": "54.38",
        "projectile3": "39.99",
        "projectile4": "178.2",
    }
    assert r.dynamics.evaluations <= 29  # 29 before the warm starts
