"""Per-observation residuals go to residuals.csv, not into report.json (issue 10)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from reboundfit.report.format import short_float
from reboundfit.report.json_report import RESIDUAL_COLUMNS, write_residuals
from reboundfit.run.fit import run_fit

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = sorted(str(p) for p in (ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))


def keys_anywhere(obj) -> set[str]:
    if isinstance(obj, dict):
        return set(obj) | set().union(*(keys_anywhere(v) for v in obj.values()))
    if isinstance(obj, list):
        return set().union(*(keys_anywhere(v) for v in obj)) if obj else set()
    return set()


def test_report_json_points_to_residuals_csv_with_one_row_per_observation(tmp_path):
    r = run_fit(SAMPLE, tmp_path / "out", plots=False)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["joint_fit"]["residuals"] == {
        "file": "residuals.csv",
        "rows": len(r.joint.residuals),
        "columns": list(RESIDUAL_COLUMNS),
    }
    assert "normalized" not in keys_anywhere(rep) and "value_m" not in keys_anywhere(rep)  # no per-drop list
    with open(tmp_path / "out" / "residuals.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == RESIDUAL_COLUMNS
    body = rows[1:]
    camp = r.campaign
    talc_live = int(((camp.drops.surface == "talc") & (camp.drops.rebound_height > 0)).sum())
    n_clean = int((camp.drops.surface == "clean").sum())
    assert len(body) == len(r.joint.residuals) == talc_live + n_clean + len(camp.critical)
    assert {b[0] for b in body} == {"talc", "clean", "stuck", "critical"}
    for row, res in zip(body, r.joint.residuals, strict=True):
        assert row[:4] == [res.block, res.indenter, res.source, str(res.row)]
        for cell, value in zip(row[4:], (res.drop_height_m, res.value_m, res.normalized), strict=True):
            assert (cell == "") if value is None else float(cell) == float(f"{value:.15g}")  # 15 digits, exactly
    md = (tmp_path / "out" / "report.md").read_text()
    assert "`residuals.csv`" in md


def test_without_a_joint_fit_there_is_no_residuals_file(tmp_path):
    from dataclasses import replace

    r = replace(run_fit(SAMPLE, None), joint=None, joint_error="joint fit: not run")
    r.write(tmp_path / "out", plots=False)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        ".rebound-manifest.json",
        "heights.csv",
        "indenters.csv",
        "parameters.csv",
        "parameters.tex",
        "report.html",
        "report.json",
        "report.md",
    ]
    assert "residuals.csv" not in (tmp_path / "out" / "report.md").read_text()


def test_the_columnar_writer_writes_what_csv_writer_writes_for_the_rows(tmp_path):
    """Quoted names, non-finite values, -0.0 and repeated heights (each distinct one formatted once)."""
    from types import SimpleNamespace

    import numpy as np

    from reboundfit.fitting.result import Residual, Residuals

    rng = np.random.default_rng(1)
    n = 120_000  # more than one chunk
    heights = np.array([0.02, 0.05, 0.1, 0.2, 1e-05, 1e16 / 3])
    res = Residuals(
        rng.choice(["talc", "clean", "stuck", "critical"], n).astype(object),
        rng.choice(["ball3", 'steel "7"', "a, b", "#2 steel"], n).astype(object),
        rng.choice(["drops.csv", "my, drops.csv"], n).astype(object),
        rng.integers(1, 10**6, n),
        np.where(rng.random(n) < 0.1, np.nan, heights[rng.integers(0, len(heights), n)]),
        rng.choice([-0.0, 0.0, np.inf, np.nan, 1.5e-300, 0.1], n) * rng.choice([1.0, 1 / 3], n),
        rng.standard_normal(n),
    )
    assert list(Residuals.from_rows(res)) == list(res) and res[-1] == list(res)[-1] and isinstance(res[3], Residual)
    path = tmp_path / "r.csv"
    assert write_residuals(SimpleNamespace(residuals=res), path) == n
    want = io.StringIO()
    w = csv.writer(want, lineterminator="\n")
    w.writerow(RESIDUAL_COLUMNS)

    def cell(x):  # floats as the report writes them: 15 significant digits, shortest repr
        return short_float(x) if isinstance(x, float) else x

    w.writerows(
        [cell(x) for x in (r.block, r.indenter, r.source, r.row, r.drop_height_m, r.value_m, r.normalized)] for r in res
    )
    assert path.read_text(encoding="utf-8") == want.getvalue()


def test_the_float_cells_are_short_float_of_each_value_at_every_magnitude():
    """The one-format-per-cell path keeps short_float's promise: integers, ±0, subnormals, 1e14-1e16, neighbours."""
    import numpy as np

    from reboundfit.report.json_report import _float_cells

    rng = np.random.default_rng(4)
    with np.errstate(over="ignore"):
        x = rng.standard_normal(40_000) * 10.0 ** rng.uniform(-323, 308, 40_000)
    edges = [0.0, -0.0, 5e-324, 2.2250738585072014e-308, 1e-300, 1.7976931348623157e308, 0.0001, 9.9999999999999999e-5]
    edges += [99999999999999.99, 999999999999999.9, 1e14, 1e15, 1e16, 2.0000000000000004, 0.1 + 0.2, 33.6 * 1e-3]
    decades = 10.0 ** np.arange(-20.0, 20.0)
    x = np.concatenate([x, edges, np.arange(-300, 300) * 0.25, decades, decades * (1 - 1e-15), decades * (1 + 1e-15)])
    x = x[np.isfinite(x)]
    with np.errstate(over="ignore"):
        x = np.concatenate([x, np.nextafter(x, np.inf), np.nextafter(x, -np.inf), [np.nan, np.inf, -np.inf]])
    want = [short_float(v) if np.isfinite(v) else "" for v in x.tolist()]
    assert _float_cells(x) == want
    mostly_zero = np.where(rng.random(x.size) < 0.6, rng.choice([0.0, -0.0], x.size), x)  # its own path
    assert _float_cells(mostly_zero) == [short_float(v) if np.isfinite(v) else "" for v in mostly_zero.tolist()]
