"""The vectorised reading of a drops file agrees with the row-by-row reader, value for value.

``csv_io.fast_drops`` reads a valid drops file column by column; on any doubt it records nothing
and the row-by-row reader (the reference, kept in the module) reads the file and raises the
located error.  These tests disable the fast path to get the reference, on generated files of
20,000 rows with everything the reader accepts, and check that errors deep in a big file still
name their row and column.
"""

from __future__ import annotations

import numpy as np
import pytest

from reboundfit.campaign import read
from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import InputError

HEADER = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"


def generated_rows(n: int, seed: int = 3) -> list[list[str]]:
    """``n`` valid drop rows: catalog names with and without sizes, a custom indenter, stuck drops,
    repeated rows, spaces, case, exponents and signs."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        kind = i % 5
        h = float(rng.uniform(5.0, 900.0))
        hp = 0.0 if rng.random() < 0.1 else h * float(rng.uniform(0.05, 0.7))
        if kind == 0:
            name, dia, mass = "ball3", "", ""
        elif kind == 1:
            name, dia, mass = " Ball2 ", "3", "0.112"
        elif kind == 2:
            name, dia, mass = "steel #7", "5.0", "0.5100"
        elif kind == 3:
            name, dia, mass = "projectile1", "", ""
        else:
            name, dia, mass = "ball6", "1.2e1", ""
        surface = ("talc", "clean", " CLEAN", "Talc")[i % 4]
        hs = f"{h:.6g}" if i % 7 else f"+{h / 1000:.7f}E3"
        hps = "0" if hp == 0.0 else f"{hp:.5g}"
        rows.append([name, dia, mass, surface, hs, hps])
    rows[10] = list(rows[5])  # an exact duplicate
    rows[1000] = list(rows[5])
    return rows


def text_of(rows: list[list[str]], delimiter: str = ",") -> str:
    lines = ["# a generated campaign", HEADER.replace(",", delimiter)]
    for i, r in enumerate(rows):
        cells = [c.replace(".", ",") for c in r] if delimiter == ";" else r
        lines.append(delimiter.join(cells))
        if i % 997 == 0:
            lines += ["", "# a comment", delimiter * 5]
    return "\n".join(lines) + "\n"


def read_both(path, monkeypatch):
    """(fast, reference) campaigns and warnings of one file."""
    w_fast: list = []
    fast = read_campaign([path], warnings=w_fast)
    with monkeypatch.context() as m:
        m.setattr(read, "fast_drops", lambda *a, **k: False)
        w_ref: list = []
        ref = read_campaign([path], warnings=w_ref)
    return fast, w_fast, ref, w_ref


def assert_same(a, b) -> None:
    for f in ("indenter", "surface", "source"):
        assert getattr(a.drops, f).tolist() == getattr(b.drops, f).tolist(), f
    for f in ("drop_height", "rebound_height", "row"):
        x, y = getattr(a.drops, f), getattr(b.drops, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f  # bit for bit, not approximately
    assert a.indenters == b.indenters


@pytest.mark.parametrize("delimiter", [",", ";"])
def test_fast_path_gives_the_reference_arrays_and_warnings(tmp_path, monkeypatch, delimiter):
    rows = generated_rows(20_000)
    p = tmp_path / "drops.csv"
    p.write_text(text_of(rows, delimiter), encoding="utf-8")
    calls = []
    real = read.fast_drops
    monkeypatch.setattr(read, "fast_drops", lambda *a: calls.append(real(*a)) or calls[-1])
    fast, w_fast, ref, w_ref = read_both(p, monkeypatch)
    assert calls == [True]  # the fast path did read it
    assert len(fast.drops) == 20_000
    assert_same(fast, ref)
    assert w_fast == w_ref and any(w.code == "duplicate_rows" for w in w_fast)
    # Known values, independent of either path: the custom indenter and a converted height.
    assert fast.indenters["steel #7"].diameter == pytest.approx(5e-3) and fast.indenters["ball6"].diameter == 0.012
    i = int(np.flatnonzero(fast.drops.row == 1)[0])
    assert fast.drops.drop_height[i] == pytest.approx(float(rows[0][4].lstrip("+")) / 1000)


def test_fast_path_across_two_files_and_a_critical_heights_file(tmp_path, monkeypatch):
    rows = generated_rows(4_000, seed=5)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text(text_of(rows[:2500]), encoding="utf-8")
    b.write_text(text_of(rows[2500:]).replace("steel #7,5.0", "steel #7,5.000001"), encoding="utf-8")
    c = tmp_path / "c.csv"
    c.write_text("indenter,diameter_mm,mass_g,critical_height_mm\nball3,,,86.3\nsteel #7,5,0.51,40\n", encoding="utf-8")
    b.write_text(b.read_text(encoding="utf-8") + ",".join(rows[0]) + "\n", encoding="utf-8")  # a's row 1, again
    w_fast: list = []
    fast = read_campaign([b, c, a], warnings=w_fast)
    with monkeypatch.context() as m:
        m.setattr(read, "fast_drops", lambda *x, **k: False)
        w_ref: list = []
        ref = read_campaign([b, c, a], warnings=w_ref)
    assert_same(fast, ref)
    assert w_fast == w_ref and any(f"{b} row" in w.message for w in w_fast if w.code == "duplicate_rows")


@pytest.mark.parametrize(
    "names", [("01", "1", "1.0"), ("True", "1", "0"), ("01", " 01", "1e0"), ("True", "false", "TRUE")]
)
def test_names_that_read_as_numbers_keep_their_text_on_the_fast_path(tmp_path, monkeypatch, names):
    # pandas makes categories that all read as numbers (or booleans) numbers or booleans: the text must stay.
    rows = [
        [names[i % 3], "4" if i % 2 else "4.0", "0.262", "talc", f"{100 + i}", f"{50 + i / 7:.4g}"] for i in range(300)
    ]
    p = tmp_path / "d.csv"
    p.write_text(HEADER + "\n" + "\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")
    calls = []
    real = read.fast_drops
    monkeypatch.setattr(read, "fast_drops", lambda *a: calls.append(real(*a)) or calls[-1])
    fast, w_fast, ref, w_ref = read_both(p, monkeypatch)
    assert calls == [True]
    assert_same(fast, ref)
    assert w_fast == w_ref
    assert sorted(set(fast.drops.indenter.tolist())) == sorted({n.strip() for n in names})


@pytest.mark.parametrize(
    ("line", "read_fast"),
    [
        ("#ball3,4,0.262,talc,100,60", True),  # a commented-out data row is a comment
        ("  \t ", True),  # a line of white space
        (" , ,,\t, , ", True),  # a row of blank fields
        ("ball3,\u00a04\u00a0,0.262,talc,\u2003100,60\u00a0", True),  # white space that str.strip removes
        ("ball3,4,0.262,talc,100,60,", False),  # a field too many: the row reader names the row
    ],
)
def test_skipped_and_unusual_lines_read_as_the_row_reader_reads_them(tmp_path, monkeypatch, line, read_fast):
    body = [",".join(r) for r in generated_rows(3_000)]
    body.insert(1500, line)
    p = tmp_path / "d.csv"
    p.write_text(HEADER + "\n" + "\n".join(body) + "\n\n", encoding="utf-8")
    calls = []
    real = read.fast_drops
    monkeypatch.setattr(read, "fast_drops", lambda *a: calls.append(real(*a)) or calls[-1])
    if not read_fast:
        with pytest.raises(InputError, match="has 7 fields") as exc:
            read_campaign([p])
        assert calls == [False] and exc.value.row == 1501
        return
    fast, w_fast, ref, w_ref = read_both(p, monkeypatch)
    assert calls == [True]
    assert_same(fast, ref)
    assert w_fast == w_ref


@pytest.mark.parametrize("cell", ["inf", "+nan", "1e999", " 1 2", "0x10", "1d5"])
def test_a_height_that_numpy_might_read_is_refused_with_its_row(tmp_path, cell):
    rows = generated_rows(3_000)
    rows[2222][5] = cell
    p = tmp_path / "drops.csv"
    p.write_text(HEADER + "\n" + "\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match="not a") as exc:
        read_campaign([p])
    assert exc.value.row == 2223 and exc.value.column == "rebound_height_mm"


@pytest.mark.parametrize(
    ("row", "column", "cell", "words"),
    [
        (15_000, "rebound_height_mm", "1_5", "not a number: '1_5' (no '_' in numbers)"),
        (12_345, "drop_height_mm", "nan", "not a finite number"),
        (19_999, "drop_height_mm", "1e999", "not a finite number"),
        (17_001, "rebound_height_mm", "99999", "rebound higher than its drop"),
        (16_000, "indenter", " ", "empty indenter name"),
        (14_000, "surface", "glass", "unknown surface 'glass'"),
        (13_000, "diameter_mm", "4.5", "diameter of 'ball2' is 4.5 here but 3"),
        (18_000, "mass_g", "-1", "mass must be > 0"),
        (11_000, "drop_height_mm", "", "empty cell"),
    ],
)
def test_an_error_deep_in_a_big_file_names_its_row_and_column(tmp_path, row, column, cell, words):
    rows = generated_rows(20_000)
    if column == "diameter_mm":
        row = next(i for i in range(row, row + 5) if "Ball2" in rows[i - 1][0])
    rows[row - 1][HEADER.split(",").index(column)] = cell
    p = tmp_path / "drops.csv"
    p.write_text(HEADER + "\n" + "\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")
    with pytest.raises(InputError) as exc:
        read_campaign([p])
    msg = str(exc.value)
    assert words in msg and exc.value.row == row and exc.value.column == column, msg


def test_a_quoted_name_or_a_short_row_goes_to_the_row_reader(tmp_path):
    rows = generated_rows(3_000)
    body = [",".join(r) for r in rows]
    body[100] = '"ball3, the third",4,0.262,talc,100,60'
    p = tmp_path / "q.csv"
    p.write_text(HEADER + "\n" + "\n".join(body) + "\n", encoding="utf-8")
    assert "ball3, the third" in set(read_campaign([p]).drops.indenter)
    body[2000] = "ball3,,,talc,100"
    p.write_text(HEADER + "\n" + "\n".join(body) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match="has 5 fields but the header has 6") as exc:
        read_campaign([p])
    assert exc.value.row == 2001


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_campaign_order_is_the_lexsort_of_indenter_surface_and_heights(seed):
    # Ties in every key (repeated heights, stuck drops, -0.0 beside 0.0): equal keys keep reading order.
    rng = np.random.default_rng(seed)
    n = 5_000
    group = rng.integers(0, 7, n)
    h = np.round(rng.uniform(0.01, 0.9, n), 3)
    hp = np.where(rng.random(n) < 0.2, 0.0, np.round(h * rng.uniform(0.1, 0.7, n), 4))
    hp[rng.random(n) < 0.05] = -0.0
    assert np.array_equal(read._order(group, h, hp), np.lexsort((hp, h, group)))
    assert read._order(group[:0], h[:0], hp[:0]).size == 0
