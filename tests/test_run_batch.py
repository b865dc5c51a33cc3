"""Batch over samples: ``rebound fit A/ B/ C/ --out cmp`` (reboundfit.run.batch) and fit.toml."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

from reboundfit.campaign.data import write_critical_csv, write_drops_csv
from reboundfit.diagnostics import InputError
from reboundfit.outputs import MANIFEST_NAME, read_manifest
from reboundfit.params import PAPER
from reboundfit.report.batch_summary import SUMMARY_COLUMNS
from reboundfit.report.format import md_text
from reboundfit.run.batch import run_batch
from reboundfit.settings import read_settings
from reboundfit.simulation.closed_form import synthetic_campaign

ROOT = Path(__file__).resolve().parents[1]
FIT_PAGE = (ROOT / "docs" / "fit.md").read_text(encoding="utf-8")
INDENTERS = ("ball2", "ball3", "ball4", "ball6")


def write_sample(folder: Path, kw: float, seed: int, young_modulus: float = PAPER.young_modulus) -> Path:
    """A small closed-form campaign (four balls, talc, measured h_c) as the two CSVs of a sample folder."""
    params = replace(PAPER, kw=kw, young_modulus=young_modulus)
    c = synthetic_campaign(params, INDENTERS, clean_factors=(0.7, 1.5, 3.0, 6.0, 12.0), seed=seed)
    folder.mkdir(parents=True)
    d = c.drops
    inds = [c.indenters[n] for n in d.indenter]
    write_drops_csv(
        folder / "drops.csv",
        SimpleNamespace(
            indenter=list(d.indenter),
            surface=list(d.surface),
            diameter=[i.diameter for i in inds],
            mass=[i.mass for i in inds],
            measured_drop_height=list(d.drop_height),
            measured_rebound_height=list(d.rebound_height),
        ),
    )
    cr = c.critical
    write_critical_csv(
        folder / "critical_heights.csv",
        SimpleNamespace(
            indenter=list(cr.indenter),
            diameter=[c.indenters[n].diameter for n in cr.indenter],
            mass=[c.indenters[n].mass for n in cr.indenter],
            measured=list(cr.critical_height),
        ),
    )
    return folder


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> Path:
    """Three sample folders: A and B fit, 'broken $x$' has a drops file with a bad row."""
    base = tmp_path_factory.mktemp("batch")
    write_sample(base / "A", kw=35.0, seed=1)
    write_sample(base / "B", kw=50.0, seed=2, young_modulus=1.5e6)
    (base / "B" / "fit.toml").write_text("young_modulus = 1.5e6\n")
    bad = base / "broken $x$"
    bad.mkdir()
    (bad / "drops.csv").write_text(
        "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\nball3,,,clean,1oo,12\n"
    )
    return base


@pytest.fixture(scope="module")
def batch(samples):
    seen = []
    res = run_batch(
        [samples / "A", samples / "B", samples / "broken $x$"],
        samples / "cmp",
        progress=lambda done, total, r: seen.append((done, total, r.sample.name, r.ok)),
        formats=("png",),
    )
    return res, seen


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def test_two_reports_summary_rows_and_the_failure(batch, samples):
    res, seen = batch
    out = samples / "cmp"
    assert [(s.sample.name, s.ok) for s in res.samples] == [("A", True), ("B", True), ("broken $x$", False)]
    assert seen == [(1, 3, "A", True), (2, 3, "B", True), (3, 3, "broken $x$", False)]
    for name in ("A", "B"):
        assert (out / name / "report.json").is_file() and (out / name / "parameters.csv").is_file()
        assert read_manifest(out / name) is not None  # each sample folder is a normal report folder
    assert not (out / "broken $x$").exists()
    err = res.failed[0].error
    assert "row 1" in err and "drop_height_mm" in err
    cols, rows = read_rows(out / "summary.csv")
    assert tuple(cols) == SUMMARY_COLUMNS
    assert [r["sample"] for r in rows] == ["A", "B", "broken $x$"]
    assert rows[2]["error"] == err and rows[2]["alpha0"] == "" and rows[0]["error"] == ""
    # the numbers are each sample's joint fit, to the 15 significant digits the CSVs are written with
    for row, s in zip(rows[:2], res.samples[:2], strict=True):
        p = s.result.parameters
        for name in ("alpha0", "n", "kw", "w"):
            assert float(row[name]) == float(f"{p.loc[name, 'value']:.15g}")
            assert float(row[f"{name}_stderr"]) == float(f"{p.loc[name, 'stderr']:.15g}")
        for name in ("beta", "psi"):
            assert float(row[name]) == float(f"{p.loc[name, 'value']:.15g}")
        assert int(row["warnings"]) == len(json.loads((out / row["sample"] / "report.json").read_text())["warnings"])
    # B's fit.toml set E, and ⟨k·w⟩ recovers each sample's truth within 4 stderr
    assert res.samples[1].result.young_modulus == 1.5e6 and res.samples[0].result.young_modulus == PAPER.young_modulus
    for row, truth in zip(rows[:2], (35.0, 50.0), strict=True):
        assert abs(float(row["kw"]) - truth) < 4 * float(row["kw_stderr"])
    md = (out / "summary.md").read_text()
    assert md_text("broken $x$") in md and md_text(err) in md and "![comparison](comparison.png)" in md
    manifest = read_manifest(out)
    assert manifest["command"] == "fit"
    assert {"summary.csv", "summary.md", "comparison.png", "A/report.md", f"B/{MANIFEST_NAME}"} <= set(
        manifest["files"]
    )
    page = (out / "summary.html").read_text(encoding="utf-8")  # the table and the comparison figure, inlined
    assert "summary.html" in manifest["files"] and "A/report.html" in manifest["files"]
    assert page.count('<img src="data:image/png;base64,') == 1 and "broken $x$" in page and ' src="http' not in page
    assert sorted(p.name for p in samples.iterdir()) == ["A", "B", "broken $x$", "cmp"]  # no temp folder left


def test_comparison_figure_labels_are_mathtext_and_names_literal(batch):
    from reboundfit.report.batch_summary import comparison_figure

    res, _ = batch
    fig = comparison_figure(res.summary)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[0] == r"$\alpha_0$" and labels[1] == "$n$" and labels[2].startswith(r"$\langle k\,w\rangle$")
    ticks = [t.get_text() for t in fig.axes[-1].get_xticklabels()]
    assert ticks == ["A", "B", r"broken \$x\$"]  # $ escaped: mathtext does not parse a user's name


def test_fit_toml_keys_checked(tmp_path):
    f = tmp_path / "fit.toml"
    f.write_text("young_modulus = 2e6\npoisson = 0.49\nk = 1000\nprocedure_n = 0.6\nbootstrap = 10\nseed = 3\n")
    assert read_settings(f) == {
        "young_modulus": 2e6,
        "poisson": 0.49,
        "k": 1000.0,
        "procedure_n": 0.6,
        "bootstrap": 10,
        "seed": 3,
        "fix": {},
        "bounds": {},
    }
    for text, words in (
        ("young_modulos = 2e6\n", "young_modulos: unknown setting"),
        ("poisson = 0.7\n", "poisson: must be a Poisson's ratio"),
        ("bootstrap = -1\n", "bootstrap: must be a whole number with 0 <= value"),
        ("k = true\n", "k: must be a number"),
        ("young_modulus = \n", "not a valid TOML"),
    ):
        f.write_text(text)
        with pytest.raises(InputError, match=re.escape(words)):
            read_settings(f)


def test_bad_fit_toml_fails_that_sample_only(tmp_path):
    write_sample(tmp_path / "ok", kw=35.0, seed=4)
    write_sample(tmp_path / "bad", kw=35.0, seed=5)
    (tmp_path / "bad" / "fit.toml").write_text("poisson = 2\n")
    res = run_batch([tmp_path / "ok", tmp_path / "bad"], tmp_path / "cmp", plots=False)
    assert [s.ok for s in res.samples] == [True, False]
    assert "fit.toml: poisson:" in res.failed[0].error
    assert not (tmp_path / "cmp" / "comparison.png").exists()


def test_refusals_write_nothing(tmp_path, samples):
    with pytest.raises(InputError, match="not a folder"):
        run_batch([samples / "A", samples / "A" / "drops.csv"], tmp_path / "o")
    (tmp_path / "x" / "A").mkdir(parents=True)
    with pytest.raises(InputError, match="two samples named 'A'"):
        run_batch([samples / "A", tmp_path / "x" / "A"], tmp_path / "o")
    assert not (tmp_path / "o").exists()


def rebound(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_mixing_folders_and_files_is_refused(samples, tmp_path):
    r = rebound("fit", str(samples / "A"), str(samples / "B" / "drops.csv"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("error: give either sample folders or CSV files, not both")
    assert not (tmp_path / "o").exists()


def test_documented_batch_example(tmp_path):
    """The batch example of docs/fit.md, verbatim in bash, next to the repository's sample_data: its printed output."""
    m = re.search(r"<!-- batch-example -->\n```bash\n(.+?)\n```\n\n.*?\n\n```console\n(.+?)```", FIT_PAGE, re.S)
    assert m, "docs/fit.md has no batch example"
    script, shown = m.group(1), m.group(2)
    (tmp_path / "sample_data").symlink_to(ROOT / "sample_data")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    r = subprocess.run(["bash", "-e", "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2, r.stderr  # one sample (empty) failed
    assert r.stdout + r.stderr == shown
    out = tmp_path / "cmp"
    assert (out / "soft" / "parameters.csv").is_file() and (out / "comparison.png").is_file()
    assert [row["sample"] for row in read_rows(out / "summary.csv")[1]] == ["empty", "soft", "stiff"]
    # the summary holds the sample report's numbers, to the 15 significant digits the CSVs are written with
    baseline = json.loads((out / "soft" / "report.json").read_text())["kw"]["value"]
    assert float(read_rows(out / "summary.csv")[1][1]["kw"]) == float(f"{baseline:.15g}")


def test_when_every_sample_fails_nothing_is_written(tmp_path):
    (tmp_path / "e1").mkdir()
    (tmp_path / "e2").mkdir()
    with pytest.raises(InputError, match=r"no sample could be fitted: e1: .*no CSV files.*; e2: "):
        run_batch([tmp_path / "e1", tmp_path / "e2"], tmp_path / "cmp")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e1", "e2"]


# --- issue 24: batches on every core, any executor ------------------------------------------------


def test_jobs_2_writes_the_same_batch_in_the_order_given(batch, samples, tmp_path):
    # Two spawned workers: the same summary.csv byte for byte, the same report numbers, the failed
    # sample reported beside the others, and no private temporary folder left anywhere.
    from reboundfit.run.batch import process_pool

    serial, _ = batch
    seen = []
    with process_pool(2) as pool:
        res = run_batch(
            [samples / "A", samples / "B", samples / "broken $x$"],
            tmp_path / "cmp",
            progress=lambda done, total, r: seen.append((done, total, r.sample.name)),
            formats=("png",),
            executor=pool,
        )
    assert [(s.sample.name, s.ok) for s in res.samples] == [("A", True), ("B", True), ("broken $x$", False)]
    assert [d for d, _, _ in seen] == [1, 2, 3] and sorted(n for _, _, n in seen) == ["A", "B", "broken $x$"]
    assert (tmp_path / "cmp" / "summary.csv").read_bytes() == (samples / "cmp" / "summary.csv").read_bytes()
    assert res.failed[0].error == serial.failed[0].error
    for name in ("A", "B"):
        a = json.loads((samples / "cmp" / name / "report.json").read_text())
        b = json.loads((tmp_path / "cmp" / name / "report.json").read_text())
        for rep in (a, b):  # what may differ between two runs: when, and how long each step took
            del rep["provenance"], rep["joint_fit"]["timing_s"]
        assert a == b
        assert read_manifest(tmp_path / "cmp" / name) is not None  # each sample folder still a report folder
    manifest = read_manifest(tmp_path / "cmp")
    assert set(manifest["files"]) == set(read_manifest(samples / "cmp")["files"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp"]
    assert (tmp_path / "cmp" / "comparison.png").is_file() and (tmp_path / "cmp" / "A" / "figures").is_dir()


class Recording:
    """An executor that runs each task at once, here, and records the samples in the order submitted."""

    def __init__(self) -> None:
        self.order: list[str] = []

    def submit(self, fn, /, *args, **kw):
        from concurrent.futures import Future

        self.order.append(args[0].name)
        fut: Future = Future()
        fut.set_result(fn(*args, **kw))
        return fut


def test_the_largest_sample_is_submitted_first_and_results_stay_in_order(tmp_path):
    # Unreadable CSVs of 10, 300 and 50 lines fail fast: submitted largest first, reported in the order given.
    from reboundfit.run.batch import find_samples, map_samples
    from reboundfit.settings import FitSettings

    for name, lines in (("small", 10), ("big", 300), ("mid", 50)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "drops.csv").write_text("not,a,campaign\n" * lines, encoding="utf-8")
    samples = find_samples([tmp_path / n for n in ("small", "big", "mid")])
    pool, done = Recording(), []
    map_samples(samples, FitSettings(), pool, lambda i, out: done.append((i, out.result.sample.name)))  # type: ignore[arg-type]
    assert pool.order == ["big", "mid", "small"]
    assert sorted(done) == [(0, "small"), (1, "big"), (2, "mid")]


def imported(module: str) -> bool:
    """Whether ``module`` is imported in this process (a task for the workers of process_pool)."""
    return module in sys.modules


def test_process_pool_starts_its_workers_at_once_and_preloads():
    # The workers exist when process_pool returns (no task submitted yet), and have imported `preload`
    # before their first task (colorsys: a module nothing of reboundfit imports).
    import multiprocessing

    from reboundfit.run.batch import process_pool

    with process_pool(2, None, ("colorsys",)) as pool:
        assert len(multiprocessing.active_children()) >= 2
        assert pool.submit(imported, "colorsys").result(timeout=120)
        assert not pool.submit(imported, "wave").result(timeout=120)  # what it was not told to import


def test_jobs_flag_only_with_sample_folders(samples, tmp_path):
    r = rebound("fit", str(samples / "A" / "drops.csv"), "--jobs", "2", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.startswith("error: --jobs fits the samples of a batch in parallel")
    r = rebound("fit", str(samples / "A"), "--jobs", "0", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_usable_cores_follow_the_affinity():
    from reboundfit.run.batch import usable_cores

    assert usable_cores() == len(os.sched_getaffinity(0)) >= 1


def gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie left to an init that does not reap counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rpartition(b")")[2].split()[0] == b"Z"
    except OSError:
        return True


def test_ctrl_c_with_jobs_2_stops_every_worker_and_leaves_nothing(samples, tmp_path):
    # Ctrl-C reaches the whole process group while the workers fit: exit 130, one line, every worker
    # gone, no output folder, no temporary folder beside it nor in TMPDIR (the workers' own).
    from reboundfit.cli.common import descendants

    for i in range(4):
        write_sample(tmp_path / f"s{i}", kw=35.0, seed=10 + i)
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    args = [*(str(tmp_path / f"s{i}") for i in range(4)), "--jobs", "2", "--out", str(tmp_path / "o")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "reboundfit", "fit", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=env,
    )
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and proc.poll() is None:
        workers = descendants(proc.pid)
        if len(workers) >= 2 and any(tmp_path.glob(".o.rebound-tmp-*")):
            break
        time.sleep(0.05)
    time.sleep(1.0)  # the workers are importing or fitting
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip() == "error: stopped by SIGINT"
    assert len(workers) >= 2
    deadline = time.monotonic() + 10  # multiprocessing's resource tracker ends by itself, just after the parent
    while time.monotonic() < deadline and not all(map(gone, workers)):
        time.sleep(0.05)
    assert all(map(gone, workers)), [pid for pid in workers if not gone(pid)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s0", "s1", "s2", "s3", "tmpdir"]
    assert list(tmpdir.iterdir()) == []


def frames_of(folder: Path):
    import pandas as pd

    return pd.read_csv(folder / "drops.csv"), pd.read_csv(folder / "critical_heights.csv")


def test_fit_batch_takes_folders_frames_and_any_executor(samples, batch):
    # The notebook API: a folder (its fit.toml applies), a (drops, critical) pair of DataFrames and a
    # broken folder; serial and on a thread pool: the same table, in the order given, the failure named.
    from concurrent.futures import ThreadPoolExecutor

    import reboundfit

    assert {"fit_batch", "BatchRun"} <= set(dir(reboundfit))
    items = {"A": samples / "A", "B frames": frames_of(samples / "B"), "broken": samples / "broken $x$"}
    serial = reboundfit.fit_batch(items, young_modulus=1.5e6)
    with ThreadPoolExecutor(2) as pool:
        threaded = reboundfit.fit_batch(items, pool, young_modulus=1.5e6)
    for run in (serial, threaded):
        assert list(run.summary.index) == ["A", "B frames", "broken"]
        assert [s.sample.name for s in run.failed] == ["broken"] and "drop_height_mm" in run.failed[0].error
        assert run.results["broken"] is None and run.results["A"].young_modulus == 1.5e6
    assert serial.summary.equals(threaded.summary)
    # B as DataFrames with E = 1.5 MPa gives B's folder fit (its fit.toml sets the same E)
    b = batch[0].samples[1].summary
    assert serial.summary.loc["B frames", "kw"] == pytest.approx(b["kw"], rel=1e-9)
    assert "2 of 3 samples fitted" in repr(serial)


def test_fit_batch_refuses_bad_arguments(samples):
    import reboundfit

    with pytest.raises(InputError, match=r"executor must be a concurrent\.futures\.Executor"):
        reboundfit.fit_batch([samples / "A"], executor=4)
    with pytest.raises(InputError, match="two samples named 'A'"):
        reboundfit.fit_batch([samples / "A", samples / "A"])
    with pytest.raises(InputError, match="no sample given"):
        reboundfit.fit_batch([])
    with pytest.raises(InputError, match="young_modulos"):
        reboundfit.fit_batch([samples / "A"], young_modulos=1e6)


def test_fit_batch_on_a_dask_local_cluster(samples, batch):
    # dask.distributed's executor, as docs/api.md shows: the same numbers as the serial batch.
    distributed = pytest.importorskip("distributed")
    import reboundfit

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            run = reboundfit.fit_batch([samples / "A", samples / "B"], client.get_executor())
    assert list(run.summary.index) == ["A", "B"] and not run.failed
    for name, row in zip(("A", "B"), batch[0].summary[:2], strict=True):
        assert run.summary.loc[name, "kw"] == row["kw"] and run.summary.loc[name, "n"] == row["n"]
