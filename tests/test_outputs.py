"""JSON output never carries NaN, infinities or numpy scalars."""

import json

import numpy as np

from reboundfit.outputs import finite_or_none, json_safe


def test_json_safe_cleans_nested_numpy_and_non_finite_values():
    obj = {
        "a": np.float64(1.5),
        "b": [float("nan"), np.inf, np.int64(3)],
        "c": np.array([1.0, np.nan]),
        "d": np.bool_(True),
        "e": (True, None, "x"),
        4: -0.0,
    }
    out = json_safe(obj)
    assert out == {"a": 1.5, "b": [None, None, 3], "c": [1.0, None], "d": True, "e": [True, None, "x"], "4": -0.0}
    json.dumps(out, allow_nan=False)
    assert type(out["b"][2]) is int and type(out["d"]) is bool


def test_finite_or_none():
    assert finite_or_none(np.float32(2.0)) == 2.0
    assert finite_or_none("3") == 3.0
    assert finite_or_none(float("inf")) is None
    assert finite_or_none("abc") is None
    assert finite_or_none(True) is None
    assert finite_or_none(None) is None
