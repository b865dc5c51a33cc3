"""``rebound bench``: the accuracy-versus-time table, its plot, and the uncertainties section."""

import json
import sys
import time

import pytest

from reboundfit.cli.app import main
from reboundfit.run import bench


@pytest.fixture(scope="module")
def small():
    b = bench.setup()
    mp = pytest.MonkeyPatch()
    mp.setattr(bench, "METHODS_QUICK", {"DOP853": (1e-3, 1e-6, 1e-9), "RK45": (1e-3,)})
    try:
        yield bench.drop_rows(quick=True, repeats=1, bench=b)
    finally:
        mp.undo()


def test_bench_setup_is_ball3_with_the_dynamic_critical_height(small):
    b, _ = small
    assert b.indenter == "ball3"
    assert b.eq17_critical_height == pytest.approx(0.08413, rel=1e-3)
    assert b.critical_height / b.eq17_critical_height == pytest.approx(0.643, abs=0.005)


def test_bench_rows_error_falls_with_rtol(small):
    _, rows = small
    assert {r["height"] for r in rows} == {"near", "far"}
    for label in ("near", "far"):
        dop = [r for r in rows if r["height"] == label and r["method"] == "DOP853"]
        errs = [r["rel_error"] for r in dop]
        assert errs[0] > errs[1] > errs[2]
        assert errs[2] < 1e-6
        assert all(abs(r["residual_rel"]) < 100 * r["rtol"] for r in dop)
        cf = next(r for r in rows if r["height"] == label and r["model"] == "closed form")
        assert cf["batch_size"] == 100_000 and cf["time_per_drop_s"] < 1e-5
    # Near the dynamics' h_c the closed form (Eq 17's h_c is 1.55 times higher) predicts a stuck ball.
    near_cf = next(r for r in rows if r["height"] == "near" and r["model"] == "closed form")
    assert near_cf["stuck"] and near_cf["rel_error"] == pytest.approx(1.0)


def test_bench_table_and_plot(small, tmp_path):
    b, rows = small
    text = bench.format_drop_table(b, rows)
    assert "reference: DOP853 at rtol 1e-13" in text and "closed form" in text and "RK45" in text
    from reboundfit.report.figures.context import save_figure

    (path,) = save_figure(bench.error_time_figure(b, rows), tmp_path / "bench.png")
    assert path.stat().st_size > 10_000


def test_bench_cli_quick_json_with_uncertainties(monkeypatch, capsys):
    monkeypatch.setattr(bench, "METHODS_QUICK", {"DOP853": (1e-3, 1e-6)})
    monkeypatch.setattr(bench, "TARGET_RTOLS", (1e-6, 1e-7))
    monkeypatch.setattr(sys, "argv", ["rebound", "bench", "--quick", "--repeats", "1", "--json"])
    with pytest.raises(SystemExit) as exc:
        main()
    out = capsys.readouterr().out
    assert exc.value.code == 0
    obj = json.loads(out)
    assert {r["method"] for r in obj["drops"]} == {"Eq 18", "DOP853"}
    assert [t["height"] for t in obj["target"]] == ["near", "far"]
    unc = obj["uncertainties"]
    assert [r["method"] for r in unc] == ["covariance", "profile", "bootstrap-100", "bootstrap-1000"]
    text = bench.format_uncertainty_table(unc)
    assert "bootstrap-1000" in text and "alpha0" in text


def test_bench_cli_refuses_existing_plot(tmp_path, monkeypatch, capsys):
    p = tmp_path / "plot.png"
    p.write_bytes(b"x")
    monkeypatch.setattr(sys, "argv", ["rebound", "bench", "--quick", "--plot", str(p)])
    with pytest.raises(SystemExit) as exc:
        main()
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--force" in err


def test_bench_rows_reach_the_caller_as_they_are_measured():
    from reboundfit.run import bench

    seen = []
    setup, rows = bench.drop_rows(quick=True, repeats=1, on_row=lambda r: seen.append(dict(r)))
    assert seen == rows and len(rows) > 2
    table = bench.format_drop_table(setup, rows)
    assert table.splitlines()[4:-2] == [bench.format_drop_row(r) for r in rows]


# --- issue 24: rebound bench --jobs ---------------------------------------------------------------


def slow_row(i: int, delay: float, cpu: bool = False) -> dict:
    time.sleep(delay)
    return {"i": i, "cpu": cpu, "done": time.monotonic()}


def test_gather_on_an_executor_gives_rows_in_order_as_soon_as_those_above_are_done():
    # Row 1 is slow, rows 0 and 2 fast: row 0 reaches on_row before row 1 is done, row 2 only after it.
    from concurrent.futures import ThreadPoolExecutor

    seen = []
    tasks = [(f"row {i}", (i, d)) for i, d in enumerate((0.0, 0.6, 0.0))]
    with ThreadPoolExecutor(3) as pool:
        rows = bench.gather(slow_row, tasks, pool, on_row=lambda r: seen.append((r["i"], time.monotonic())))
    assert [r["i"] for r in rows] == [0, 1, 2] and [i for i, _ in seen] == [0, 1, 2]
    assert all(r["cpu"] for r in rows)  # timed in CPU time on an executor
    assert seen[0][1] < rows[1]["done"] <= seen[1][1] <= seen[2][1]
    serial = bench.gather(slow_row, tasks[:1], None)
    assert serial[0]["cpu"] is False  # and in wall time without one


def test_bench_jobs_2_same_rows_in_cpu_time(small, monkeypatch, capsys):
    # On two spawned workers: the same rows in the same order (the same h' to the last digit: the drops
    # do not depend on the process), each timed in its worker's CPU time, printed as they come.
    b, serial = small
    monkeypatch.setattr(bench, "METHODS_QUICK", {"DOP853": (1e-3, 1e-6, 1e-9), "RK45": (1e-3,)})
    monkeypatch.setattr(sys, "argv", ["rebound", "bench", "--quick", "--repeats", "1", "--jobs", "2", "--json"])
    with pytest.raises(SystemExit) as exc:
        main()
    out = capsys.readouterr().out
    assert exc.value.code == 0
    obj = json.loads(out)
    rows = obj["drops"]
    keys = [(r["height"], r["method"], r["rtol"]) for r in rows]
    assert keys == [(r["height"], r["method"], r["rtol"]) for r in serial]
    assert [r["rebound_height_m"] for r in rows] == [r["rebound_height_m"] for r in serial]
    assert {r["clock"] for r in rows} == {"cpu"} and {r["clock"] for r in serial} == {"wall"}
    assert all(r["time_per_drop_s"] > 0 for r in rows)
    assert [t["height"] for t in obj["target"]] == ["near", "far"] and {t["clock"] for t in obj["target"]} == {"cpu"}
    unc = obj["uncertainties"]
    assert [r["method"] for r in unc] == ["covariance", "profile", "bootstrap-100", "bootstrap-1000"]
    assert all(r["clock"] == "cpu" and r["interval_time_s"] is None and r["time_s"] > 0 for r in unc)
    text = bench.format_uncertainty_table(unc)
    assert "CPU time of each row's worker" in text and "CPU [s]" in text
    table = bench.format_drop_table(b, rows, jobs=2)
    assert "CPU/drop" in table.splitlines()[3] and "CPU time of its worker" in table.splitlines()[1]
    assert "of CPU time" in bench.format_drop_footer(rows)


def test_bench_jobs_flag_in_help_says_what_the_times_mean():
    import subprocess

    r = subprocess.run([sys.executable, "-m", "reboundfit", "bench", "--help"], capture_output=True, text=True)
    flat = " ".join(r.stdout.replace("│", " ").split())
    assert r.returncode == 0 and "--jobs" in flat and "CPU time of its worker" in flat and "not wall time" in flat
