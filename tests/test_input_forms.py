"""The forms of a drops file (issue 19, item 1): restitution e = √(h'/h) beside the drop height, or the
impact and rebound speeds in place of both heights (h = v²/2g); each gives the fit of the same heights."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reboundfit.campaign.data import drop_form, heights_from_forms
from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import InputError
from reboundfit.units import STANDARD_GRAVITY as G

HEAD = "indenter,surface,"
ROWS = [("ball3", "talc", 20.0, 12.8), ("ball3", "talc", 40.0, 25.1), ("ball3", "clean", 30.0, 0.0)]


def heights_csv() -> str:
    return HEAD + "drop_height_mm,rebound_height_mm\n" + "".join(f"{i},{s},{h!r},{hp!r}\n" for i, s, h, hp in ROWS)


def restitution_csv() -> str:
    body = "".join(f"{i},{s},{h!r},{math.sqrt(hp / h)!r}\n" for i, s, h, hp in ROWS)
    return HEAD + "drop_height_mm,restitution\n" + body


def speeds_csv() -> str:
    v = [(math.sqrt(2 * G * h * 1e-3), math.sqrt(2 * G * hp * 1e-3)) for _, _, h, hp in ROWS]
    body = "".join(f"{i},{s},{a!r},{b!r}\n" for (i, s, _, _), (a, b) in zip(ROWS, v, strict=True))
    return HEAD + "impact_speed_m_s,rebound_speed_m_s\n" + body


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("make", [restitution_csv, speeds_csv])
def test_every_form_reads_as_the_same_heights(tmp_path, make):
    ref = read_campaign(write(tmp_path, "h.csv", heights_csv())).drops
    got = read_campaign(write(tmp_path, "f.csv", make())).drops
    np.testing.assert_allclose(got.drop_height, ref.drop_height, rtol=1e-12)
    np.testing.assert_allclose(got.rebound_height, ref.rebound_height, rtol=1e-12, atol=1e-15)
    assert got.stuck.tolist() == ref.stuck.tolist() and got.row.tolist() == ref.row.tolist()


def test_the_pure_conversion_takes_a_mapping_or_a_frame():
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame({"impact_speed": [2.0, 3.0], "rebound_speed": [1.0, 0.0], "surface": ["talc", "clean"]})
    got = heights_from_forms(frame)
    assert got.form == "speeds"
    np.testing.assert_allclose(got.drop_height, [4 / (2 * G), 9 / (2 * G)])
    np.testing.assert_allclose(got.rebound_height, [1 / (2 * G), 0.0])
    e = heights_from_forms({"drop_height": np.array([0.5, 0.5]), "restitution": np.array([0.8, np.nan])})
    assert e.rebound_height[0] == pytest.approx(0.32) and math.isnan(e.rebound_height[1])  # empty: not read


@pytest.mark.parametrize(
    ("columns", "words", "column", "row"),
    [
        ({"drop_height": [0.1, 0.2], "restitution": [0.5, 1.01]}, "restitution above 1", "restitution", 2),
        ({"drop_height": [0.1], "restitution": [-0.1]}, "must be >= 0", "restitution", 1),
        ({"impact_speed": [2.0, np.nan], "rebound_speed": [1.0, 1.0]}, "empty cell", "impact_speed", 2),
        ({"impact_speed": [2.0], "rebound_speed": [2.5]}, "rebound above its drop", "rebound_speed", 1),
        ({"impact_speed": [0.0], "rebound_speed": [0.0]}, "must be > 0", "impact_speed", 1),
        ({"drop_height": [0.1], "rebound_height": [0.05], "restitution": [0.7]}, "same thing", "restitution", None),
        ({"drop_height": [0.1], "impact_speed": [1.4], "rebound_speed": [1.0]}, "same thing", "impact_speed", None),
        ({"impact_speed": [1.4]}, "missing required column", "rebound_speed_m_s", None),
    ],
)
def test_bad_values_name_the_column_and_row(columns, words, column, row):
    with pytest.raises(InputError, match=words) as exc:
        heights_from_forms({k: np.asarray(v, dtype=float) for k, v in columns.items()}, path="d.csv")
    assert (exc.value.file, exc.value.column, exc.value.row) == ("d.csv", column, row)


def test_the_reader_names_file_row_and_header_and_exits_2(tmp_path):
    from reboundfit.cli.app import app, register_commands

    bad = write(tmp_path, "e.csv", HEAD + "drop_height_cm,restitution\nball3,talc,2,0.6\nball3,talc,2,1.3\n")
    with pytest.raises(InputError, match="restitution above 1") as exc:
        read_campaign(bad)
    assert (exc.value.row, exc.value.column) == (2, "restitution")
    unit = write(tmp_path, "u.csv", HEAD + "impact_speed_km_h,rebound_speed_m_s\nball3,talc,2,1\n")
    with pytest.raises(InputError, match="unknown unit suffix") as exc:
        read_campaign(unit)
    register_commands(["fit"])
    r = CliRunner().invoke(app, ["fit", str(bad), "--json", "--no-plots"])
    assert r.exit_code == 2 and "row 2" in r.output and "Traceback" not in r.output, r.output


def test_status_and_empty_cells_work_in_every_form(tmp_path):
    text = HEAD + "status,drop_height_mm,restitution\nball3,talc,,20,0.6\nball3,clean,stuck,30,\nball3,clean,,30,\n"
    camp = read_campaign(write(tmp_path, "s.csv", text))
    assert sorted(camp.drops.stuck.tolist()) == [False, True]
    assert len(camp.unread) == 1 and camp.unread.status.tolist() == ["not_measured"]
    clash = HEAD + "status,impact_speed_m_s,rebound_speed_m_s\nball3,talc,stuck,2,1\n"
    with pytest.raises(InputError, match="status stuck"):
        read_campaign(write(tmp_path, "c.csv", clash))


def test_the_form_names():
    assert drop_form(["indenter", "drop_height", "rebound_height"]) == "heights"
    assert drop_form(["drop_height", "restitution"]) == "restitution"
    assert drop_form(["impact_speed", "rebound_speed", "surface"]) == "speeds"


def test_the_templates_of_the_docs_read_as_the_same_drops():
    from reboundfit.campaign.read import CsvText

    text = (Path(__file__).resolve().parents[1] / "docs" / "inputs.md").read_text(encoding="utf-8")
    import re

    blocks = dict(re.findall(r"<!-- template: (\w+) -->\n```\n(.+?)```", text, re.S))
    assert set(blocks) == {"heights", "restitution", "speeds"}
    got = {form: read_campaign([CsvText(f"{form}.csv", csv)]).drops for form, csv in blocks.items()}
    for form in ("restitution", "speeds"):  # the templates are rounded to 3-4 digits
        np.testing.assert_allclose(got[form].drop_height, got["heights"].drop_height, rtol=2e-3)
        np.testing.assert_allclose(got[form].rebound_height, got["heights"].rebound_height, rtol=2e-3)
        assert got[form].stuck.tolist() == got["heights"].stuck.tolist()


@pytest.mark.parametrize("make", [restitution_csv, speeds_csv])
def test_the_fast_and_the_row_reader_record_the_same_values(tmp_path, make):
    text = make()
    head, body = text.split("\n", 1)
    quoted = head + "\n" + body.replace("ball3", '"ball3"')  # a quote sends the file to the row reader
    fast = read_campaign(write(tmp_path, "fast.csv", text)).drops
    rows = read_campaign(write(tmp_path, "rows.csv", quoted)).drops
    assert fast.drop_height.tolist() == rows.drop_height.tolist()
    assert fast.rebound_height.tolist() == rows.rebound_height.tolist()
