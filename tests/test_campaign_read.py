"""Reading campaign CSV files: kinds, units, tolerance of real-world files, and every refusal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reboundfit.campaign.read import read_campaign
from reboundfit.catalog import CATALOG
from reboundfit.diagnostics import InputError

DROPS = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\n"
CRIT = "indenter,diameter_mm,mass_g,critical_height_mm\n"


def write(tmp_path, name, text, mode="w"):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def test_drops_and_critical_heights_in_si(tmp_path):
    d = write(tmp_path, "d.csv", DROPS + "ball3,,,clean,100,12.5\nball3,,,talc,200,125\nball6,,,clean,10,0\n")
    c = write(tmp_path, "c.csv", CRIT + "ball3,,,84.1\n")
    camp = read_campaign([d, c])
    assert len(camp.drops) == 3 and len(camp.critical) == 1
    assert camp.critical.critical_height[0] == pytest.approx(0.0841)
    talc = camp.talc
    assert talc.drop_height[0] == pytest.approx(0.2) and talc.rebound_height[0] == pytest.approx(0.125)
    assert camp.clean.stuck.tolist() == [False, True]
    assert camp.indenters["ball3"] == CATALOG["ball3"]
    assert camp.indenters["ball6"].mass == pytest.approx(4.077e-3)


def test_unit_suffixes_convert_to_si(tmp_path):
    d = write(
        tmp_path,
        "d.csv",
        "indenter,diameter_um,mass_mg,surface,drop_height_cm,rebound_height_m\nmine,4000,262,clean,10,0.0125\n",
    )
    c = write(tmp_path, "c.csv", "indenter,diameter_cm,mass_kg,critical_height_m\nmine,0.4,0.000262,0.0841\n")
    camp = read_campaign([d, c])
    ind = camp.indenters["mine"]
    assert (ind.diameter, ind.mass, ind.kind) == (pytest.approx(4e-3), pytest.approx(2.62e-4), "custom")
    assert camp.drops.drop_height[0] == pytest.approx(0.1)
    assert camp.drops.rebound_height[0] == pytest.approx(0.0125)
    assert camp.critical.critical_height[0] == pytest.approx(0.0841)


def test_bom_spaces_case_comments_blank_lines_and_column_order(tmp_path):
    text = (
        "\ufeff# a comment before the header\n"
        " Rebound_Height_MM , Surface , Indenter , Drop_Height_MM , notes\n"
        "\n"
        " 12.5 ,  CLEAN , Ball 3 , 100 , first\n"
        "# a comment between rows\n"
        "125, Talc ,BALL3, 200, second\n"
    )
    camp = read_campaign(write(tmp_path, "d.csv", text), warnings=(w := []))
    assert camp.drops.surface.tolist() == ["clean", "talc"]
    assert set(camp.drops.indenter) == {"ball3"}
    assert camp.drops.rebound_height.tolist() == pytest.approx([0.0125, 0.125])
    assert camp.drops.row.tolist() == [2, 4]  # data rows counted from the header, blank/comment lines included
    assert any("ignored column" in x and "notes" in x for x in map(str, w))


def test_semicolon_and_decimal_commas_are_read_correctly(tmp_path):
    eu = write(
        tmp_path,
        "eu.csv",
        "indenter;diameter_mm;mass_g;surface;drop_height_mm;rebound_height_mm\nmine;4,5;0,3;clean;100,5;12,25\n",
    )
    us = write(tmp_path, "us.csv", DROPS + "mine,4.5,0.3,clean,100.5,12.25\n")
    a, b = read_campaign(eu), read_campaign(us)
    assert a.drops.drop_height.tolist() == b.drops.drop_height.tolist() == [pytest.approx(0.1005)]
    assert a.drops.rebound_height.tolist() == pytest.approx([0.01225])
    assert a.indenters["mine"] == b.indenters["mine"]


def test_custom_indenter_size_given_once_applies_to_all_rows(tmp_path):
    d = write(tmp_path, "d.csv", DROPS + "cap,5,0.4,clean,100,10\ncap,,,clean,200,40\n")
    camp = read_campaign(d)
    assert camp.indenters["cap"].diameter == pytest.approx(5e-3)
    assert len(camp.drops) == 2


def test_file_order_does_not_matter(tmp_path):
    a = write(tmp_path, "a.csv", DROPS + "ball3,,,clean,100,12\nball1,,,clean,500,30\n")
    b = write(tmp_path, "b.csv", DROPS + "ball6,,,talc,100,62\nball3,,,clean,50,0\n")
    c = write(tmp_path, "c.csv", CRIT + "ball3,,,84\n")
    x, y = read_campaign([a, b, c]), read_campaign([c, b, a])
    for field in ("indenter", "surface", "drop_height", "rebound_height", "row", "source"):
        assert getattr(x.drops, field).tolist() == getattr(y.drops, field).tolist()
    assert x.critical.critical_height.tolist() == y.critical.critical_height.tolist()


def test_duplicate_rows_are_kept_and_warned(tmp_path):
    d = write(
        tmp_path,
        "d.csv",
        DROPS + "ball3,,,clean,100,12\nball3,,,clean,100,12\nball3,,,clean,50,0\nball3,,,clean,50,0\n",
    )
    camp = read_campaign(d, warnings=(w := []))
    assert len(camp.drops) == 4
    dup = [str(x) for x in w if "duplicate" in str(x)]
    assert len(dup) == 1 and dup[0].startswith("1 duplicate drop row")  # repeated stuck drops are not flagged
    assert "row 2 = " in dup[0]


def test_catalog_mismatch_is_warned_and_the_file_wins(tmp_path):
    d = write(tmp_path, "d.csv", DROPS + "ball3,4.5,,clean,100,12\n")
    camp = read_campaign(d, warnings=(w := []))
    assert camp.indenters["ball3"].diameter == pytest.approx(4.5e-3)
    assert camp.indenters["ball3"].mass == pytest.approx(0.262e-3)
    assert any("differs from Table I" in x for x in map(str, w))


def test_a_file_without_size_and_mass_columns_is_fine_for_catalog_names(tmp_path):
    d = write(tmp_path, "d.csv", "indenter,surface,drop_height_mm,rebound_height_mm\nprojectile2,clean,100,20\n")
    assert read_campaign(d).indenters["projectile2"] == CATALOG["projectile2"]


def test_critical_heights_only_is_read_with_a_warning(tmp_path):
    c = write(tmp_path, "c.csv", CRIT + "ball3,,,84\nball6,,,10.5\n")
    camp = read_campaign(c, warnings=(w := []))
    assert len(camp.drops) == 0 and len(camp.critical) == 2
    assert any("only critical heights" in x for x in map(str, w))


BAD = [
    # (name, content, expected row, expected column, words in the message)
    ("empty file", b"", None, None, "empty"),
    ("blank file", "\n  \n", None, None, "empty"),
    ("header only", DROPS, None, None, "no data rows"),
    ("comments only", "# nothing here\n", None, None, "empty"),
    ("missing column", "indenter,surface,drop_height_mm\nball3,clean,100\n", None, "rebound_height_mm", "missing"),
    ("unknown kind", "a,b,c\n1,2,3\n", None, None, "kind of file"),
    (
        "unknown unit",
        "indenter,surface,drop_height_in,rebound_height_mm\nball3,clean,4,1\n",
        None,
        "drop_height_in",
        "unit",
    ),
    (
        "column twice",
        "indenter,surface,drop_height_mm,drop_height_m,rebound_height_mm\nball3,clean,1,1,1\n",
        None,
        "drop_height_m",
        "twice",
    ),
    ("non-numeric", DROPS + "ball3,,,clean,100,12\nball3,,,clean,abc,12\n", 2, "drop_height_mm", "not a number"),
    ("nan", DROPS + "ball3,,,clean,100,nan\n", 1, "rebound_height_mm", "finite"),
    ("empty height", DROPS + "ball3,,,clean,,12\n", 1, "drop_height_mm", "empty"),
    ("negative drop", DROPS + "ball3,,,clean,-100,12\n", 1, "drop_height_mm", "> 0"),
    ("zero drop", DROPS + "ball3,,,clean,0,0\n", 1, "drop_height_mm", "> 0"),
    ("negative rebound", DROPS + "ball3,,,clean,100,-1\n", 1, "rebound_height_mm", ">= 0"),
    ("zero size", DROPS + "cap,0,0.3,clean,100,12\n", 1, "diameter_mm", "> 0"),
    ("negative mass", DROPS + "cap,4,-0.3,clean,100,12\n", 1, "mass_g", "> 0"),
    ("zero critical", CRIT + "ball3,,,0\n", 1, "critical_height_mm", "> 0"),
    (
        "rebound above drop",
        DROPS + "ball3,,,clean,100,12\nball3,,,talc,100,101\n",
        2,
        "rebound_height_mm",
        "higher than its drop",
    ),
    ("unknown surface", DROPS + "ball3,,,wet,100,12\n", 1, "surface", "unknown surface"),
    ("empty surface", DROPS + "ball3,,,,100,12\n", 1, "surface", "unknown surface"),
    ("unknown indenter", DROPS + "ball3,,,clean,100,12\nmarble,,,clean,100,12\n", 2, "diameter_mm", "unknown indenter"),
    ("mass missing", DROPS + "marble,5,,clean,100,12\n", 1, "mass_g", "unknown indenter"),
    ("empty indenter", DROPS + ",4,0.3,clean,100,12\n", 1, "indenter", "empty indenter"),
    ("conflicting size", DROPS + "cap,5,0.4,clean,100,12\ncap,6,0.4,clean,200,50\n", 2, "diameter_mm", "5"),
    ("field count", DROPS + "ball3,,,clean,100,12,5\n", 1, None, "fields"),
    ("decimal comma in a comma file", DROPS + "ball3,,,clean,100,12,5\n", 1, None, "decimal comma"),
    (
        "ambiguous number",
        "indenter;surface;drop_height_mm;rebound_height_mm\nball3;clean;1.000,5;12\n",
        1,
        "drop_height_mm",
        "ambiguous",
    ),
    ("binary NUL", bytes(range(256)) * 4, None, None, "binary"),
    ("binary no NUL", b"\x89PNG\r\n\x1a\n\xff\xfe\xfa" * 50, None, None, "UTF-8"),
    ("control characters", "indenter,surface\x07\x01,drop_height_mm\n", None, None, "control"),
    (
        "both kinds in one file",
        "indenter,surface,drop_height_mm,rebound_height_mm,critical_height_mm\nball3,clean,1,1,1\n",
        None,
        "surface",
        "either drops or critical",
    ),
]


@pytest.mark.parametrize(("case", "content", "row", "column", "words"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_refused_with_file_row_and_column(tmp_path, case, content, row, column, words):
    p = write(tmp_path, "bad.csv", content)
    with pytest.raises(InputError) as info:
        read_campaign([p])
    err = info.value
    msg = str(err)
    assert "\n" not in msg
    assert err.file == str(p) and msg.startswith(str(p))
    assert err.row == row
    assert err.column == column
    assert words in msg
    if row is not None:
        assert f"row {row}" in msg
    if column is not None:
        assert f"column '{column}'" in msg


def test_missing_file_and_folder_are_refused(tmp_path):
    with pytest.raises(InputError, match="no such file") as info:
        read_campaign([tmp_path / "nope.csv"])
    assert info.value.file == str(tmp_path / "nope.csv")
    with pytest.raises(InputError, match="folder"):
        read_campaign([tmp_path])
    with pytest.raises(InputError, match="no campaign file"):
        read_campaign([])


def test_conflicting_size_across_files_names_both_places(tmp_path):
    a = write(tmp_path, "a.csv", DROPS + "cap,5,0.4,clean,100,12\n")
    b = write(tmp_path, "b.csv", CRIT + "cap,5,0.5,80\n")
    with pytest.raises(InputError) as info:
        read_campaign([a, b])
    assert info.value.file == str(b) and info.value.row == 1 and info.value.column == "mass_g"
    assert str(a) in str(info.value)


def test_same_size_in_other_units_is_not_a_conflict(tmp_path):
    a = write(tmp_path, "a.csv", DROPS + "cap,5,0.4,clean,100,12\n")
    b = write(tmp_path, "b.csv", "indenter,diameter_cm,mass_mg,critical_height_mm\ncap,0.5,400,80\n")
    assert read_campaign([a, b]).indenters["cap"].diameter == pytest.approx(5e-3)


LENGTH = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}
MASS = {"kg": 1.0, "g": 1e-3, "mg": 1e-6}


@settings(max_examples=25, deadline=None)
@given(
    lu=st.sampled_from(sorted(LENGTH)),
    hu=st.sampled_from(sorted(LENGTH)),
    mu=st.sampled_from(sorted(MASS)),
    d=st.floats(1e-4, 0.05),
    m=st.floats(1e-6, 0.01),
    h=st.lists(st.floats(1e-3, 2.0), min_size=1, max_size=5),
    frac=st.floats(0.0, 1.0),
)
def test_any_units_round_trip_to_the_same_si_values(tmp_path_factory, lu, hu, mu, d, m, h, frac):
    lines = [f"indenter,diameter_{lu},mass_{mu},surface,drop_height_{hu},rebound_height_{hu}"]
    for x in h:
        lines.append(f"x,{d / LENGTH[lu]!r},{m / MASS[mu]!r},clean,{x / LENGTH[hu]!r},{frac * x / LENGTH[hu]!r}")
    p = tmp_path_factory.mktemp("units") / "d.csv"
    p.write_text("\n".join(lines) + "\n")
    camp = read_campaign(p)
    assert camp.indenters["x"].diameter == pytest.approx(d, rel=1e-12)
    assert camp.indenters["x"].mass == pytest.approx(m, rel=1e-12)
    assert np.sort(camp.drops.drop_height) == pytest.approx(np.sort(h), rel=1e-12)
    assert np.all(camp.drops.rebound_height <= camp.drops.drop_height * (1 + 1e-12))
