"""Parameter sets: immutability, JSON round trip, malformed files named with their location."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reboundfit.diagnostics import InputError
from reboundfit.equations import contact
from reboundfit.params import PAPER, load_parameters, parameters_from_dict, save_parameters


def test_paper_set_is_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER.alpha0 = 0.7  # type: ignore[misc]


def test_round_trip(tmp_path):
    p = PAPER.with_(alpha0=0.6, n=0.6, kw=20.0)
    save_parameters(p, tmp_path / "p.json")
    q = load_parameters(tmp_path / "p.json")
    assert q == p and q.w == pytest.approx(20.0 / 1440)


def test_plain_numbers_and_w_instead_of_k(tmp_path):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"alpha0": 0.6, "kw": 30.0, "w": 0.025}))
    q = load_parameters(f)
    assert q.k == pytest.approx(1200.0) and q.young_modulus == PAPER.young_modulus


def test_reads_a_fit_report_shape():
    report = {
        "alpha0": {"value": 0.62, "stderr": 0.01},
        "n": {"value": 0.56, "stderr": 0.02},
        "kw": {"value": 33.0, "stderr": 2.0},
        "k": {"value": 1440.0},
        "young_modulus": {"value": 0.9e6},
    }
    q = parameters_from_dict(report, source="report.json")
    assert (q.alpha0, q.n, q.kw, q.young_modulus) == (0.62, 0.56, 33.0, 0.9e6)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("{not json", "malformed JSON"),
        ("[1, 2]", "JSON object"),
        ('{"alpha0": "high"}', "alpha0"),
        ('{"alpha0": 1.7}', "alpha0"),
        ('{"n": 2.2}', "n"),
        ('{"young_modulus": {"value": 0.89, "unit": "MPa"}}', "unit"),
        ('{"kw": NaN}', "kw"),
    ],
)
def test_malformed_files_are_refused_with_location(tmp_path, text, needle):
    f = tmp_path / "bad.json"
    f.write_text(text)
    with pytest.raises(InputError) as info:
        load_parameters(f)
    assert str(f) in str(info.value) and needle in str(info.value)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_parameters(tmp_path / "absent.json")
    b = tmp_path / "b.json"
    b.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(InputError):
        load_parameters(b)


@given(st.floats(1e-6, 1e2), st.floats(0.05, 1.9), st.floats(1.0, 1e5))
@settings(max_examples=80, deadline=None)
def test_crack_speed_inverts_the_drag_law(speed, n, k):
    w = 0.024
    g = contact.driving_energy(speed, w, k, n)
    # Recovering V from G subtracts w from G: the excess k V^n carries a relative rounding error of
    # about eps/(k V^n), which the 1/n power passes on to V divided by n.
    drag = k * speed**n
    tol = 1e-10 + 4 * np.finfo(float).eps * (1 + drag) / drag / n
    assert contact.crack_speed(g, w, k, n) == pytest.approx(speed, rel=tol)


def test_crack_is_pinned_below_w_and_finite_at_extremes():
    v = contact.crack_speed(np.array([0.0, 0.01, 0.024, 1e6]), 0.024, 1440.0, 0.05)
    assert v[0] == v[1] == v[2] == 0.0 and np.isfinite(v[3]) and v[3] > 0
