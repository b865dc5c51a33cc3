"""Helpful refusals of the reader (issue 19 item 5): one case a row, the outcome asserted.

A missing required column lists the columns found and how to name the one that looks meant; a wide
repeat layout is read in the ``rebound_height_<k>_<unit>`` form (one row a repeat, the file's row
numbers in messages) and refused with the long form otherwise; inches (``_in``) are read.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from reboundfit.campaign.read import FrameSource, read_campaign
from reboundfit.diagnostics import InputError

WIDE = (
    "indenter,surface,drop_height_mm,rebound_height_1_mm,rebound_height_2_mm,rebound_height_3_mm\n"
    "ball3,talc,100,62,61,\n"
    "ball3,clean,200,70,71,72\n"
    "ball3,clean,100,,,\n"
)

REFUSALS = [
    (
        "drop_height without a unit",
        "indenter,surface,drop_height,rebound_height_mm\nball3,talc,100,62\n",
        [
            "missing required column",
            "found 'indenter', 'surface', 'drop_height', 'rebound_height_mm'",
            "'drop_height': add a unit suffix such as _mm",
        ],
    ),
    (
        "cor for the restitution",
        "indenter,surface,drop_height_mm,cor\nball3,talc,100,0.6\n",
        ["'cor': name it restitution"],
    ),
    ("e for the restitution", "indenter,surface,drop_height_mm,e\nball3,talc,100,0.6\n", ["'e': name it restitution"]),
    (
        "coefficient_of_restitution",
        "indenter,surface,drop_height_mm,coefficient_of_restitution\nball3,talc,100,0.6\n",
        ["'coefficient_of_restitution': name it restitution"],
    ),
    ("v_in", "indenter,surface,v_in\nball3,talc,1.2\n", ["'v_in': name it impact_speed_m_s"]),
    ("velocity", "indenter,surface,velocity\nball3,talc,1.2\n", ["'velocity': name it impact_speed_m_s"]),
    ("speed", "indenter,surface,speed\nball3,talc,1.2\n", ["'speed': name it impact_speed_m_s"]),
    (
        "Drop1/Drop2/Drop3",
        "indenter,surface,drop_height_mm,Drop1,Drop2,Drop3\nball3,talc,100,62,61,60\n",
        ["Drop1, Drop2, Drop3 look like one column per repeat", "one row per drop", "rebound_height_1_mm"],
    ),
    (
        "kind unknown, with hints",
        "name,h,cor\nball3,100,0.6\n",
        ["cannot tell the kind of file", "found 'name', 'h', 'cor'", "'cor': name it restitution"],
    ),
    (
        "wide repeats of two units",
        "indenter,surface,drop_height_mm,rebound_height_1_mm,rebound_height_2_cm\nball3,talc,100,62,6\n",
        ["different units (cm, mm)"],
    ),
]


@pytest.mark.parametrize(("name", "text", "words"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusal_says_what_to_do(tmp_path, name, text, words):
    p = tmp_path / "d.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as exc:
        read_campaign(p)
    msg = str(exc.value)
    assert str(p) in msg and "\n" not in msg and all(w in msg for w in words), msg


def test_a_wide_layout_is_melted_one_row_a_repeat(tmp_path):
    p = tmp_path / "wide.csv"
    p.write_text(WIDE, encoding="utf-8")
    camp = read_campaign(p, warnings=(w := []))
    d = camp.drops
    got = sorted(zip(d.row.tolist(), (d.drop_height * 1e3).round(6), (d.rebound_height * 1e3).round(6), strict=True))
    assert got == [(1, 100, 61), (1, 100, 62), (2, 200, 70), (2, 200, 71), (2, 200, 72)]
    assert camp.unread.row.tolist() == [3] and any("row 3" in x.message for x in w)  # no repeat at all: not read
    df = pd.read_csv(p)  # the same as a DataFrame
    frame = read_campaign(FrameSource("drops DataFrame", df))
    f = frame.drops
    assert sorted(zip(f.row.tolist(), f.rebound_height.tolist(), strict=True)) == sorted(
        zip(d.row.tolist(), d.rebound_height.tolist(), strict=True)
    )


@pytest.mark.parametrize(
    ("row_text", "row", "column", "words"),
    [
        ("ball3,talc,100,62,161,", 2, "rebound_height_2_mm", "rebound higher than its drop"),
        ("ball3,talc,100,62,61,x", 2, "rebound_height_3_mm", "not a number: 'x'"),
        ("ball3,talc,100,62", 2, None, "has 4 fields but the header has 6"),
    ],
)
def test_an_error_in_a_wide_file_names_the_files_row_and_repeat_column(tmp_path, row_text, row, column, words):
    lines = WIDE.splitlines()
    lines.insert(2, row_text)
    p = tmp_path / "wide.csv"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputError) as exc:
        read_campaign(p)
    assert exc.value.row == row and exc.value.column == column and words in str(exc.value), str(exc.value)


def test_inches_are_read_as_inches(tmp_path: Path):
    p = tmp_path / "d.csv"
    p.write_text("indenter,diameter_in,mass_g,surface,drop_height_in,rebound_height_in\nsteel,0.25,1.0,talc,4,2.4\n")
    camp = read_campaign(p, warnings=(w := []))
    assert camp.drops.drop_height.tolist() == pytest.approx([4 * 0.0254])
    assert camp.drops.rebound_height.tolist() == pytest.approx([2.4 * 0.0254])
    assert camp.indenters["steel"].diameter == pytest.approx(0.25 * 0.0254)
    assert not [x for x in w if x.code == "unit_suspect"]
