"""The reader and pandas/numpy types (issue 20 item 6): one case a row, the outcome asserted.

Each row is ``(name, case, expected)``: ``case(tmp)`` reads or fits something and returns what it
ended in: ``"accepted"`` (read, and the values checked inside the case), ``"refused: <words>"``
(an :class:`~reboundfit.diagnostics.InputError` naming its row and column, no traceback) or, for the
CLI, ``"read the file"``.  DataFrames go to the validators column by column (never through CSV text).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reboundfit.campaign.read import FrameSource, read_campaign
from reboundfit.diagnostics import InputError

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"
HEADER = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"
GOOD = HEADER + "\nball3,,,talc,100,62\nball3,,,talc,200,125\nball3,,,clean,200,70\nball3,,,clean,100,0\n"


def _frame() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "indenter": ["ball3", "ball3", "steel", "steel"],
            "diameter_mm": [np.nan, np.nan, 5.0, 5.0],
            "mass_g": [np.nan, np.nan, 0.51, 0.51],
            "surface": ["talc", "clean", "talc", "clean"],
            "drop_height_mm": [100.0, 200.0, 100.0, 200.0],
            "rebound_height_mm": [62.0, 70.0, 61.0, 0.0],
        }
    )


def _read(df: pd.DataFrame) -> str:
    """Read ``df`` and compare with the same data read as plain float64/object columns."""
    try:
        camp = read_campaign(FrameSource("drops DataFrame", df))
    except InputError as exc:
        return f"refused: {exc.row} {exc.column}: {exc}"
    ref = read_campaign(FrameSource("drops DataFrame", _frame()))
    for f in ("indenter", "surface", "row"):
        assert getattr(camp.drops, f).tolist() == getattr(ref.drops, f).tolist(), f
    for f in ("drop_height", "rebound_height"):
        assert np.array_equal(getattr(camp.drops, f), getattr(ref.drops, f)), f
    assert camp.indenters == ref.indenters
    return "accepted"


def convert_dtypes(tmp: Path) -> str:
    return _read(_frame().convert_dtypes())  # string, Int64/Float64 with pd.NA


def numpy_nullable_read_csv(tmp: Path) -> str:
    p = tmp / "d.csv"
    _frame().to_csv(p, index=False)
    return _read(pd.read_csv(p, dtype_backend="numpy_nullable"))


def pyarrow_backed(tmp: Path) -> str:
    pytest.importorskip("pyarrow")
    return _read(_frame().convert_dtypes(dtype_backend="pyarrow"))


def float64_mass_with_pd_na(tmp: Path) -> str:
    df = _frame()
    df["mass_g"] = pd.array([pd.NA, pd.NA, 0.51, 0.51], dtype="Float64")
    return _read(df)


def int64_heights(tmp: Path) -> str:
    df = _frame()
    df["drop_height_mm"] = pd.array([100, 200, 100, 200], dtype="Int64")
    df["rebound_height_mm"] = np.array([62, 70, 61, 0], dtype=np.int32)
    return _read(df)


def object_column_of_numpy_floats(tmp: Path) -> str:
    df = _frame()
    df["rebound_height_mm"] = pd.Series([np.float32(62.0), np.float64(70.0), 61, 0.0], dtype=object)
    return _read(df)


def pd_na_as_a_name(tmp: Path) -> str:
    df = _frame()
    df["indenter"] = pd.array(["ball3", "ball3", pd.NA, "steel"], dtype="string")
    return _read(df)


def pd_na_in_an_object_name_column(tmp: Path) -> str:
    df = _frame()
    df["indenter"] = pd.Series(["ball3", pd.NA, "steel", "steel"], dtype=object)
    return _read(df)


def boolean_rebound_column(tmp: Path) -> str:
    df = _frame()
    df["rebound_height_mm"] = [True, False, True, False]
    return _read(df)


def boolean_size_in_an_object_column(tmp: Path) -> str:
    df = _frame()
    df["mass_g"] = pd.Series([np.nan, np.nan, True, True], dtype=object)
    return _read(df)


def pd_na_drop_height(tmp: Path) -> str:
    df = _frame()
    df["drop_height_mm"] = pd.array([100, pd.NA, 100, 200], dtype="Float64")
    return _read(df)


def true_in_a_csv_height(tmp: Path) -> str:
    p = tmp / "d.csv"
    p.write_text(GOOD.replace("100,0\n", "100,True\n"), encoding="utf-8")
    try:
        read_campaign(p)
    except InputError as exc:
        return f"refused: {exc.row} {exc.column}: {exc}"
    return "accepted"


def six_semicolons_in_a_column_name(tmp: Path) -> str:
    p = tmp / "d.csv"
    text = (HEADER + ",note;;;;;;\n") + "".join(line + ",n\n" for line in GOOD.splitlines()[1:])
    p.write_text(text, encoding="utf-8")
    camp = read_campaign(p, warnings=(w := []))
    assert camp.drops.drop_height.tolist() == pytest.approx([0.1, 0.2, 0.1, 0.2], abs=0.11)
    assert any("note;;;;;;" in d.message for d in w)
    return "accepted"


def semicolon_file_still_sniffed(tmp: Path) -> str:
    p = tmp / "d.csv"
    p.write_text(GOOD.replace(",", ";").replace("62", "62,5"), encoding="utf-8")
    camp = read_campaign(p)
    assert 0.0625 in camp.drops.rebound_height.tolist()
    return "accepted"


def fit_dot_slash_dash(tmp: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> str:
    from reboundfit.cli.app import main

    (tmp / "-").write_text(GOOD, encoding="utf-8")
    monkeypatch.setattr(sys, "stdin", None)  # reading stdin would fail loudly
    monkeypatch.setattr(sys, "argv", ["rebound", "fit", "./-", "--json", "--no-plots"])
    with pytest.raises(SystemExit) as exc:
        main()
    err = capsys.readouterr().err
    assert "<stdin>" not in err and "Traceback" not in err
    return "read the file" if exc.value.code in (0, None) else f"exit {exc.value.code}: {err[-300:]}"


def path_dash_is_a_file(tmp: Path) -> str:
    (tmp / "-").write_text(GOOD, encoding="utf-8")
    return "read the file" if len(read_campaign(Path("-")).drops) == 4 else "?"


CASES: list[tuple[str, Callable[..., str], str]] = [
    ("fit(drops.convert_dtypes())", convert_dtypes, "accepted"),
    ("read_csv(dtype_backend='numpy_nullable')", numpy_nullable_read_csv, "accepted"),
    ("pyarrow-backed columns", pyarrow_backed, "accepted"),
    ("Float64 mass with pd.NA for catalog balls", float64_mass_with_pd_na, "accepted"),
    ("Int64 and int32 heights", int64_heights, "accepted"),
    ("object column of numpy floats and ints", object_column_of_numpy_floats, "accepted"),
    (
        "pd.NA as a name (string dtype)",
        pd_na_as_a_name,
        "refused: 3 indenter: drops DataFrame, row 3, column 'indenter': empty indenter name",
    ),
    (
        "pd.NA as a name (object dtype)",
        pd_na_in_an_object_name_column,
        "refused: 2 indenter: drops DataFrame, row 2, column 'indenter': empty indenter name",
    ),
    (
        "bool rebound column",
        boolean_rebound_column,
        "refused: 1 rebound_height_mm: drops DataFrame, row 1, column 'rebound_height_mm': not a number: 'True'",
    ),
    (
        "bool mass in an object column",
        boolean_size_in_an_object_column,
        "refused: 3 mass_g: drops DataFrame, row 3, column 'mass_g': not a number: 'True'",
    ),
    (
        "pd.NA drop height",
        pd_na_drop_height,
        "refused: 2 drop_height_mm: drops DataFrame, row 2, column 'drop_height_mm': empty cell (a value is required)",
    ),
    ("True as a height in a CSV", true_in_a_csv_height, "refused: 4 rebound_height_mm"),
    ("six ';' in a column name of a comma file", six_semicolons_in_a_column_name, "accepted"),
    ("a ';' file with decimal commas", semicolon_file_still_sniffed, "accepted"),
    ("Path('-') is a file", path_dash_is_a_file, "read the file"),
]


@pytest.mark.parametrize(("name", "case", "expected"), CASES, ids=[c[0] for c in CASES])
def test_reader_type_case(name, case, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    got = case(tmp_path)
    assert got == expected or (expected.startswith("refused") and got.startswith(expected)), (name, got)


def test_fit_dot_slash_dash_reads_the_file_not_stdin(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert fit_dot_slash_dash(tmp_path, monkeypatch, capsys) == "read the file"


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: __import__("reboundfit").predict(ball=np.int64(3)).critical_height > 0, True),
        (lambda: __import__("reboundfit").predict(projectile=np.uint8(2)).critical_height > 0, True),
    ],
    ids=["predict(ball=np.int64(3))", "predict(projectile=np.uint8(2))"],
)
def test_numpy_integer_scalars_are_integers(call, expected):
    assert call() is expected or bool(call()) is expected


def test_a_boolean_is_no_integer():
    import reboundfit
    from reboundfit.diagnostics import ReboundError

    with pytest.raises(ReboundError, match="boolean"):
        reboundfit.predict(ball=True)
    from reboundfit.settings import SettingsError, parse_settings

    with pytest.raises(SettingsError, match="whole number"):
        parse_settings({"bootstrap": True}, "fit()", edge=False)
    assert parse_settings({"bootstrap": np.int64(5), "seed": np.int32(2)}, "fit()", edge=False)["bootstrap"] == 5


SCENE = ROOT / "sample_data" / "synthetic_paper_campaign" / "scene.toml"


@pytest.mark.parametrize("workers", [True, np.True_, 2.0, "2", 0])
def test_simulate_workers_must_be_a_whole_number(workers):
    import reboundfit

    with pytest.raises(InputError, match="workers must be a whole number"):
        reboundfit.simulate(SCENE, workers=workers)


def test_simulate_with_numpy_workers_and_its_drops_read_as_a_frame():
    import reboundfit

    run = reboundfit.simulate(SCENE, workers=np.int64(1))
    camp = read_campaign(FrameSource("drops DataFrame", run.drops), warnings=(w := []))
    assert len(camp.drops) == len(run.drops) and any("ignored column" in d.message for d in w)
