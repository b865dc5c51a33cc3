"""``rebound next`` / ``rebound watch`` (reboundfit.plan.sequential): from very few drops to the target."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from reboundfit.campaign.data import ErrorModel
from reboundfit.catalog import lookup
from reboundfit.cli.app import app, register_commands
from reboundfit.params import PAPER
from reboundfit.plan import information as L
from reboundfit.plan.sequential import NextRequest, candidate_grid, next_drop, run_loop

TRUTH = PAPER.with_(young_modulus=1.2e6, n=0.7, alpha0=0.55)
PRIOR = PAPER.with_(young_modulus=1.2e6)
BALLS = tuple(lookup(f"ball{i}") for i in range(1, 7))
LAB = ErrorModel(rebound_abs=0.3e-3, rebound_rel=0.02)
START = [("ball3", "talc", 0.1), ("ball3", "talc", 0.5), ("ball3", "clean", 0.2), ("ball4", "clean", 0.2),
         ("ball6", "clean", 0.2), ("ball6", "clean", 0.6)]  # fmt: skip
CSV = "indenter,surface,drop_height_mm,rebound_height_mm\n"


def test_candidates_are_on_the_rigs_grid_within_its_limits():
    req = NextRequest(BALLS[:2], PRIOR, {"n": 0.01}, 0.0123, 0.9, 0.005)
    _, surface, h = candidate_grid(req)
    mm = h * 1e3
    assert np.allclose(mm / 5, np.round(mm / 5)) and mm.min() >= 12.3 and mm.max() <= 900
    assert set(surface) == {"clean", "talc"}


def test_from_two_drops_it_chooses_a_drop_and_reports_nulls_not_numbers():
    c = L.campaign_of({b.name: b for b in BALLS}, ["ball3", "ball3"], ["talc", "clean"], [0.2, 0.3], [0.11, 0.0])
    r = next_drop(c, NextRequest(BALLS, PRIOR, {"n": 0.005}))
    assert not r.done and r.indenter in {b.name for b in BALLS} and 0.01 <= r.drop_height <= 1.0
    assert r.stderr["n"] is None and r.value["n"] is None and r.predicted_stderr["n"] is None
    assert any(w["code"] == "underdetermined" for w in r.warnings)


def test_seeded_lab_reaches_the_target_from_six_drops_and_a_wrong_guess():
    req = NextRequest(BALLS, PRIOR, {"n": 0.005})
    last, rounds = run_loop(TRUTH, req, START, LAB, seed=3, max_drops=40)
    assert last.done and last.n_drops <= 40 and last.stderr["n"] <= 0.005
    lo, hi = last.ci["n"]
    assert lo <= TRUTH.n <= hi
    assert rounds[0].stderr["n"] is None or rounds[0].stderr["n"] > 0.005  # not done at the start
    assert all(r.theta is not None for r in rounds[1:])  # warm starts handed on


def _write(path, rows):
    path.write_text(CSV + "".join(f"{a},{b},{c:g},{d:g}\n" for a, b, c, d in rows))


def test_cli_next_json_shape_and_watch_once_leaves_the_file(tmp_path):
    rng = np.random.default_rng(1)
    rows = []
    for j, (nm, s, h) in enumerate(START):
        y = L.simulate_drops(TRUTH, lookup(nm), s, np.array([h]), LAB, int(rng.integers(1e6)) + j)[0]
        rows.append((nm, s, h * 1e3, y * 1e3))
    f = tmp_path / "drops.csv"
    _write(f, rows)
    before = f.read_bytes()
    register_commands(["next", "watch"])
    args = ["--indenters", ",".join(b.name for b in BALLS), "--young-modulus", "1.2e6", "--target", "n=0.005"]
    r = CliRunner().invoke(app, ["next", str(f), *args, "--json"], prog_name="rebound")
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert set(obj["next"]) == {"indenter", "surface", "drop_height_mm"} and obj["done"] is False
    assert set(obj["stderr"]) == set(obj["predicted_stderr"]) == {"alpha0", "n", "kw"}
    assert math.isclose(obj["next"]["drop_height_mm"], round(obj["next"]["drop_height_mm"]))
    png = tmp_path / "w.png"
    r = CliRunner().invoke(app, ["watch", str(f), *args, "--once", "--png", str(png)], prog_name="rebound")
    assert r.exit_code == 0, r.output
    assert "next drop:" in r.stdout and png.stat().st_size > 1000 and f.read_bytes() == before


@pytest.mark.parametrize(
    ("extra", "words"),
    [(["--target", "q=1"], "unknown parameter 'q'"), (["--height-step-mm", "0"], "--height-step-mm"),
     (["--target", "n=0.01", "--indenters", "ball9"], "unknown indenter 'ball9'"), ([], "--target")],
)  # fmt: skip
def test_cli_bad_input_is_one_line_exit_2(tmp_path, extra, words):
    f = tmp_path / "drops.csv"
    _write(f, [("ball3", "talc", 100, 55)])
    register_commands(["next"])
    base = ["next", str(f), "--indenters", "ball3"]
    if "--target" not in extra:
        base += ["--target", "n=0.01"] if words != "--target" else []
    r = CliRunner().invoke(app, [*base, *extra], prog_name="rebound")
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0]


# A bench session of the closed-form lab (docs/bench.md): 19 drops not yet done, the 20th reaches σ(n) ≤ 0.005.
SESSION = """ball3,talc,100,54.5
ball3,talc,500,278.6
ball3,clean,200,26.6
ball4,clean,200,55.1
ball6,clean,200,74.6
ball6,clean,600,262.0
ball2,clean,926,231.6
ball1,clean,1000,107.8
ball5,clean,17,0.1
ball5,clean,16,0.0
ball6,clean,10,0.1
ball5,clean,15,0.0
ball1,clean,764,42.8
ball5,clean,17,0.0
ball6,clean,10,0.4
ball5,clean,17,0.1
ball5,clean,17,0.0
ball6,clean,10,0.2
ball3,clean,108,2.1
""".splitlines(keepends=True)
LAST = "ball1,clean,607,7.1\n"


def test_watch_follows_appended_rows_and_stops_at_the_target(tmp_path, monkeypatch):
    import reboundfit.cli.plan as cli_next

    f = tmp_path / "drops.csv"
    f.write_text(CSV + "".join(SESSION))
    sleeps = []

    def fake_sleep(seconds):  # the experimenter types the next row while watch waits
        sleeps.append(seconds)
        if len(sleeps) == 1:
            with f.open("a") as fh:
                fh.write(LAST)
        assert len(sleeps) < 5, "watch did not notice the appended row"

    monkeypatch.setattr(cli_next.time, "sleep", fake_sleep)
    register_commands(["watch"])
    args = ["watch", str(f), "--indenters", ",".join(b.name for b in BALLS), "--young-modulus", "1.2e6",
            "--target", "n=0.004", "--png", str(tmp_path / "w.png"), "--interval", "0.01"]  # fmt: skip
    # σ(n) is 0.0043 after the 19 drops of the session and 0.0033 with the appended one (replicate σ, t
    # intervals): a target of 0.004 needs exactly that row.
    r = CliRunner().invoke(app, args, prog_name="rebound")
    assert r.exit_code == 0, r.output
    assert r.stdout.count("drops so far") == 2 and "19 drops so far" in r.stdout
    assert "next drop: ball1 on clean from 607 mm" in r.stdout and "done:" in r.stdout
    assert f.read_text().endswith(LAST)
