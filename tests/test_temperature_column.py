"""A drops file's ``temperature_c`` column as a sample's temperature (issue 23 item 1, the other input)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import temperature_series as ts
from typer.testing import CliRunner

from reboundfit.diagnostics import InputError
from reboundfit.run.batch import find_samples, series_inputs
from reboundfit.settings import FitSettings

ZC = 273.15


def write_csvs(folder: Path, data, *, critical_column: bool = True, toml: float | None = None) -> Path:
    """Write ``[(T [K], campaign)]`` into one folder: drops.csv and critical_heights.csv with a temperature_c column."""
    folder.mkdir(parents=True, exist_ok=True)
    drops = ["indenter,surface,drop_height_mm,rebound_height_mm,temperature_c"]
    crit = ["indenter,critical_height_mm" + (",temperature_c" if critical_column else "")]
    for t, c in data:
        d, cr = c.drops, c.critical
        drops += [f"{d.indenter[i]},{d.surface[i]},{d.drop_height[i] * 1e3:.6g},{d.rebound_height[i] * 1e3:.6g},"
                  f"{t - ZC:g}" for i in range(len(d))]  # fmt: skip
        crit += [f"{cr.indenter[i]},{cr.critical_height[i] * 1e3:.6g}" + (f",{t - ZC:g}" if critical_column else "")
                 for i in range(len(cr))]  # fmt: skip
    (folder / "drops.csv").write_text("\n".join(drops) + "\n", encoding="utf-8")
    (folder / "critical_heights.csv").write_text("\n".join(crit) + "\n", encoding="utf-8")
    if toml is not None:
        (folder / "fit.toml").write_text(f"[conditions]\ntemperature_c = {toml:g}\n", encoding="utf-8")
    return folder


def inputs(*folders: Path):
    return series_inputs(find_samples(folders), FitSettings())


def test_one_value_gives_the_sample_its_temperature(tmp_path):
    data = ts.series(0)[:2]
    a = write_csvs(tmp_path / "A", data[:1])
    b = write_csvs(tmp_path / "B", data[1:], toml=data[1][0] - ZC)  # the column and fit.toml agree
    got = inputs(a, b)
    assert [t for t, _, _ in got] == pytest.approx([t for t, _ in data]) and [n for *_, n in got] == ["A", "B"]
    assert len(got[0][1].drops) == len(data[0][1].drops) and len(got[0][1].critical) == len(data[0][1].critical)


def test_several_values_split_the_sample_like_one_folder_per_temperature(tmp_path):
    data = ts.series(0)
    one = write_csvs(tmp_path / "all", data)
    split = inputs(one)
    assert [n for *_, n in split] == ["all @ 15 °C", "all @ 25 °C", "all @ 35 °C", "all @ 45 °C"]
    folders = ts.write_series(tmp_path / "sep", data)
    sep = inputs(*folders)
    for (t1, c1, _), (t2, c2, _) in zip(split, sep, strict=True):
        assert t1 == pytest.approx(t2)
        for attr in ("indenter", "surface", "drop_height", "rebound_height"):
            assert np.array_equal(getattr(c1.drops, attr), getattr(c2.drops, attr))
        assert np.allclose(c1.critical.critical_height, c2.critical.critical_height)
        assert sorted(c1.indenters) == sorted(c2.indenters)


def test_column_and_fit_toml_that_disagree_are_refused_naming_both(tmp_path):
    data = ts.series(0)[:1]
    f = write_csvs(tmp_path / "A", data, toml=20.0)
    with pytest.raises(InputError) as e:
        inputs(f)
    msg = str(e.value)
    assert "15 °C disagrees with [conditions] temperature_c = 20 °C" in msg and "fit.toml" in msg
    assert ".csv, row 1, column 'temperature_c'" in msg  # the first file in name order: critical_heights.csv


def test_several_values_with_a_file_without_the_column_are_refused(tmp_path):
    f = write_csvs(tmp_path / "A", ts.series(0)[:2], critical_column=False)
    with pytest.raises(InputError, match=r"critical_heights.csv.*has no temperature_c column, but .*drops.csv holds 2"):
        inputs(f)


@pytest.mark.parametrize(("cell", "words"), [("", "empty temperature"), ("warm", "not a number"),
                                             ("-300", "must be a temperature in °C")])  # fmt: skip
def test_a_bad_cell_names_file_row_and_column(tmp_path, cell, words):
    f = write_csvs(tmp_path / "A", ts.series(0)[:1])
    lines = (f / "drops.csv").read_text().splitlines()
    lines[3] = lines[3].rsplit(",", 1)[0] + "," + cell
    (f / "drops.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=words) as e:
        inputs(f)
    assert "drops.csv" in str(e.value) and "row 3" in str(e.value) and "temperature_c" in str(e.value)


def test_no_temperature_anywhere_names_both_ways(tmp_path):
    folders = ts.write_series(tmp_path, ts.series(0)[:1])
    (folders[0] / "fit.toml").unlink()
    with pytest.raises(InputError, match=r"\[conditions\] temperature_c .*or a temperature_c column"):
        inputs(*folders)


def _cli(args):
    from reboundfit.cli.app import app, register_commands

    register_commands(["fit"])
    return CliRunner().invoke(app, [str(a) for a in args])


def test_cli_series_from_one_file_and_single_fit_note(tmp_path):
    data = ts.series(1)[:2]
    one = write_csvs(tmp_path / "all", data)
    r = _cli(["fit", one, "--temperature-series", "--t-ref-c", "30", "--wlf-tg-c", "-68", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)["temperature_series"]
    assert [a["temperature_c"] for a in s["alpha0"]] == [15, 25]
    assert s["samples"] == {"all @ 15 °C": 15, "all @ 25 °C": 25}
    bad = write_csvs(tmp_path / "bad", data[:1], toml=16.0)
    r = _cli(["fit", bad, "--temperature-series", "--wlf-tg-c", "-68"])
    assert r.exit_code == 2 and "disagrees" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1
    from reboundfit.campaign.read import read_campaign

    notes: list = []
    read_campaign([str(one / "drops.csv")], warnings=notes)
    texts = [d.message for d in notes]
    assert any("'temperature_c' is read by --temperature-series only" in t for t in texts)
    assert not any("ignored column" in t for t in texts)


def test_unread_rows_and_a_dataframe_column_follow_their_temperature(tmp_path):
    import pandas as pd

    from reboundfit.campaign.read import FrameSource, read_temperatures

    f = write_csvs(tmp_path / "A", ts.series(0)[:2])
    with (f / "drops.csv").open("a", encoding="utf-8") as fh:
        fh.write("ball4,clean,300,,25\n")  # a drop whose rebound was not read, at 25 °C
    got = inputs(f)
    assert [len(c.unread) for _, c, _ in got] == [0, 1] and got[1][1].unread.drop_height[0] == pytest.approx(0.3)
    df = pd.DataFrame({"indenter": ["ball4"] * 2, "Temperature_C": [20.0, 30.0]})
    (col,) = read_temperatures([FrameSource("df", df)])
    assert col.path == "df" and col.header == "Temperature_C" and list(col.row) == [1, 2]
    assert col.temperature == pytest.approx([293.15, 303.15])
