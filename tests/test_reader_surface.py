"""One surface for a whole file (issue 19 item 6): ``--surface`` / ``surface=`` for files without the column."""

from __future__ import annotations

import sys

import pandas as pd
import pytest

from reboundfit.campaign.read import FrameSource, read_campaign
from reboundfit.diagnostics import InputError

NO_SURFACE = "indenter,drop_height_mm,rebound_height_mm\nball3,100,62\nball3,200,125\nball3,300,180\n"
WITH_SURFACE = "indenter,surface,drop_height_mm,rebound_height_mm\nball3,talc,100,62\n"


@pytest.mark.parametrize(
    ("text", "surface", "expected"),
    [
        (NO_SURFACE, "talc", ["talc"] * 3),
        (NO_SURFACE, " Clean ", ["clean"] * 3),
        (NO_SURFACE.replace("ball3,200", '"ball3",200'), "talc", ["talc"] * 3),  # the row reader
        (NO_SURFACE.replace("ball3,200,125", "# a comment\nball3,200,125"), "talc", ["talc"] * 3),
        ("indenter,drop_height_mm,rebound_height_1_mm,rebound_height_2_mm\nball3,100,62,61\n", "talc", ["talc"] * 2),
    ],
    ids=["talc", "clean any case", "quoted: row reader", "comment line", "wide repeats"],
)
def test_surface_for_a_file_without_the_column(tmp_path, text, surface, expected):
    p = tmp_path / "d.csv"
    p.write_text(text, encoding="utf-8")
    camp = read_campaign(p, surface=surface)
    assert camp.drops.surface.tolist() == expected


def test_a_file_with_its_own_surface_column_refuses_the_option(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text(NO_SURFACE, encoding="utf-8")
    b.write_text(WITH_SURFACE, encoding="utf-8")
    with pytest.raises(InputError, match="has a surface column, and the surface was also given") as exc:
        read_campaign([a, b], surface="talc")
    assert exc.value.file == str(b)


def test_errors_keep_the_files_field_count_and_a_bad_surface_is_refused(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text(NO_SURFACE + "ball3,400\n", encoding="utf-8")
    with pytest.raises(InputError, match="has 2 fields but the header has 3") as exc:
        read_campaign(p, surface="talc")
    assert exc.value.row == 4
    with pytest.raises(InputError, match="surface must be talc or clean"):
        read_campaign(p, surface="glass")


def test_a_dataframe_without_the_column_and_the_critical_file_beside_it(tmp_path):
    df = pd.DataFrame({"indenter": ["ball3"] * 2, "drop_height_mm": [100.0, 200.0], "rebound_height_mm": [62.0, 0]})
    c = tmp_path / "c.csv"
    c.write_text("indenter,critical_height_mm\nball3,86.3\n", encoding="utf-8")
    camp = read_campaign([FrameSource("drops DataFrame", df), c], surface="clean")
    assert camp.drops.surface.tolist() == ["clean", "clean"] and len(camp.critical) == 1
    with pytest.raises(InputError, match="missing required column"):
        read_campaign([FrameSource("drops DataFrame", df)])  # without it: the column is required


def test_cli_surface_flag(tmp_path, monkeypatch, capsys):
    from reboundfit.cli.app import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.csv").write_text(NO_SURFACE, encoding="utf-8")
    (tmp_path / "s.csv").write_text(WITH_SURFACE, encoding="utf-8")
    codes = []
    for args in (["d.csv", "--surface", "talc"], ["s.csv", "--surface", "talc"]):
        monkeypatch.setattr(sys, "argv", ["rebound", "fit", *args, "--json", "--no-plots"])
        with pytest.raises(SystemExit) as exc:
            main()
        codes.append((exc.value.code or 0, capsys.readouterr().err))
    assert codes[0][0] == 0, codes[0][1]
    assert codes[1][0] == 2 and "s.csv" in codes[1][1] and "Traceback" not in codes[1][1]
