"""run_fit's stage callback and figure formats (issue 10)."""

from __future__ import annotations

from pathlib import Path

import pytest

from reboundfit.diagnostics import InputError
from reboundfit.report.figures import figure_formats
from reboundfit.run.fit import run_fit

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = sorted(str(p) for p in (ROOT / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))


def test_stages_are_told_in_order(tmp_path):
    seen: list[str] = []
    run_fit(SAMPLE, tmp_path / "out", plots=False, stage=seen.append)
    assert seen == ["reading", "procedure", "joint fit", "writing"]


def test_formats_are_checked_before_any_work(tmp_path):
    with pytest.raises(InputError, match="'nope' is not a figure format"):
        run_fit([str(tmp_path / "missing.csv")], tmp_path / "out", formats="png,nope")  # not a file error
    assert not (tmp_path / "out").exists()
    run_fit(SAMPLE, None, formats="nope")  # no output folder: nothing is drawn, so nothing to check


def test_figure_formats_normalises_and_refuses_empty():
    assert figure_formats(" PNG, svg,png,.pdf") == ("png", "svg", "pdf")
    assert figure_formats(["png"]) == ("png",)
    for bad in ("", "png,", []):
        with pytest.raises(InputError, match="give one or more formats"):
            figure_formats(bad)
