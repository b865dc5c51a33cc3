"""Data safety: one test per rule of the README's "Your data is safe".

--force near inputs and foreign folders, the manifest, the no-replace final move under concurrency,
each stopping signal, the umask, stale temporary folders, and odd names round-tripping through the
CSV writer and reader.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reboundfit.campaign.data import write_critical_csv, write_drops_csv
from reboundfit.campaign.read import read_campaign
from reboundfit.diagnostics import InputError
from reboundfit.outputs import (
    MANIFEST_NAME,
    OutputRefused,
    atomic_output_dir,
    check_output_dir,
    read_manifest,
    remove_stale,
)

ROOT = Path(__file__).resolve().parents[1]
DROPS = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\n"
GOOD = DROPS + "ball3,,,talc,100,62\nball3,,,clean,200,70\nball3,,,clean,100,40\n"


def one_error(code, err, expected=2) -> str:
    assert code == expected, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def made_by_rebound(folder: Path, files=("a.txt",), force=False) -> Path:
    """A folder as rebound leaves it (files and a manifest listing them)."""
    with atomic_output_dir(folder, force, command="test") as tmp:
        for f in files:
            (tmp / f).parent.mkdir(parents=True, exist_ok=True)
            (tmp / f).write_text("ours")
    return folder


# --- 1. --force replaces only what rebound wrote ------------------------------------------------


@pytest.mark.parametrize("force", [False, True])
def test_out_that_is_or_contains_an_input_is_refused_and_nothing_is_deleted(
    run_rebound, tmp_path, monkeypatch, capsys, force
):
    data = tmp_path / "data"
    data.mkdir()
    (data / "drops.csv").write_text(GOOD)
    (data / "notes.txt").write_text("mine")
    extra = ["--force"] if force else []
    for out in (data, tmp_path, data / "drops.csv"):
        code, _, err = run_rebound(["fit", data / "drops.csv", "--out", out, "--no-plots", *extra])
        line = one_error(code, err)
        assert "input file" in line or "not a folder" in line
    # a symlinked input whose target is inside --out, and --out . from the data folder (the case)
    link_dir = tmp_path / "links"
    link_dir.mkdir()
    (link_dir / "d.csv").symlink_to(data / "drops.csv")
    code, _, err = run_rebound(["fit", link_dir / "d.csv", "--out", data, "--no-plots", *extra])
    assert "input file" in one_error(code, err)
    monkeypatch.chdir(data)
    code, _, err = run_rebound(["fit", "drops.csv", "--out", ".", "--no-plots", *extra])
    assert "current folder" in one_error(code, err)
    assert sorted(p.name for p in data.iterdir()) == ["drops.csv", "notes.txt"]
    assert (data / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("force", [False, True])
def test_root_home_and_current_folder_are_refused(tmp_path, monkeypatch, force):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    monkeypatch.chdir(tmp_path)
    for out, why in (("/", "root"), (str(tmp_path / "home"), "home"), (".", "current"), ("..", "current")):
        with pytest.raises(OutputRefused, match=why):
            check_output_dir(out, force)


def test_foreign_non_empty_folder_is_refused_with_or_without_force(run_rebound, tmp_path, monkeypatch, capsys):
    f = tmp_path / "c.csv"
    f.write_text(GOOD)
    out = tmp_path / "results"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    for extra in ([], ["--force"]):
        code, _, err = run_rebound(["fit", f, "--out", out, "--no-plots", *extra])
        assert "did not write" in one_error(code, err)
    assert (out / "thesis.tex").read_text() == "years of work"


def test_force_replaces_a_rebound_folder_but_refuses_and_keeps_unknown_files(tmp_path):
    out = made_by_rebound(tmp_path / "o", files=("a.txt", "figures/f.svg"))
    manifest = read_manifest(out)
    assert manifest is not None and manifest["tool"] == "reboundfit" and manifest["command"] == "test"
    assert manifest["files"] == ["a.txt", "figures/", "figures/f.svg"] and "written_utc" in manifest
    with pytest.raises(OutputRefused, match="--force"):
        check_output_dir(out, force=False)
    (out / "figures" / "my_notes.txt").write_text("not rebound's")
    with pytest.raises(OutputRefused, match=r"did not write.*my_notes"):
        made_by_rebound(out, files=("b.txt",), force=True)
    assert (out / "figures" / "my_notes.txt").read_text() == "not rebound's" and (out / "a.txt").exists()
    (out / "figures" / "my_notes.txt").unlink()
    with atomic_output_dir(out, force=True, command="test") as tmp:
        (tmp / "b.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "b.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".o.")]


def test_an_empty_existing_folder_is_used_and_a_symlinked_out_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    made_by_rebound(tmp_path / "empty")
    assert (tmp_path / "empty" / "a.txt").exists()
    (tmp_path / "link").symlink_to(tmp_path / "empty")
    with pytest.raises(OutputRefused, match="symbolic link"):
        check_output_dir(tmp_path / "link", force=True)


# --- 2. no check-then-act -------------------------------------------------------------------------


def test_a_folder_appearing_during_the_run_is_not_replaced(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(OutputRefused, match="appeared"):
        with atomic_output_dir(out) as tmp:
            (tmp / "x").write_text("mine")
            made_by_rebound(out, files=("theirs.txt",))  # another run finished first
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "theirs.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]
    # A foreign folder appearing is not replaced even with --force.
    out2 = tmp_path / "o2"
    with pytest.raises(OutputRefused, match="did not write"):
        with atomic_output_dir(out2, force=True) as tmp:
            out2.mkdir()
            (out2 / "user.txt").write_text("theirs")
    assert [p.name for p in out2.iterdir()] == ["user.txt"]


def test_with_force_the_last_run_wins_and_nothing_is_mixed(tmp_path):
    out = made_by_rebound(tmp_path / "o", files=("first.txt",))
    with atomic_output_dir(out, force=True) as tmp:
        (tmp / "third.txt").write_text("3")
        made_by_rebound_forced = atomic_output_dir(out, force=True)
        with made_by_rebound_forced as tmp2:  # a second forced run finishing in between
            (tmp2 / "second.txt").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "third.txt"]
    assert read_manifest(out)["files"] == ["third.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_two_concurrent_runs_to_one_out_exactly_one_writes(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text(GOOD)
    cmd = [sys.executable, "-m", "reboundfit", "fit", str(f), "--out", str(tmp_path / "o"), "--no-plots"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(p.communicate(timeout=120)[1], p.returncode)[::-1] for p in procs]
    assert sorted(code for code, _ in results) == [0, 2], results
    err = next(e for code, e in results if code == 2)
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ") and "Traceback" not in err
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        MANIFEST_NAME,
        "heights.csv",
        "indenters.csv",
        "parameters.csv",
        "parameters.tex",
        "report.html",
        "report.json",
        "report.md",
        "residuals.csv",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv", "o"]


# --- 3. signals -----------------------------------------------------------------------------------

_SIGNAL_SCRIPT = textwrap.dedent(
    """
    import json, os, subprocess, sys, time
    from reboundfit.cli import common
    from reboundfit.report import documents

    real = documents.write_reports
    info, signum = sys.argv[1], int(sys.argv[2])

    def write_then_signal(result, folder, **kw):
        real(result, folder, **kw)
        # Children of any kind: a forked one (as a figure worker) and an exec'd one.
        pid = os.fork()
        if pid == 0:
            time.sleep(60)
            os._exit(0)
        sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        kids = common.descendants()
        with open(info, "w") as f:
            json.dump({"tmp": str(folder), "kids": kids}, f)
        os.kill(os.getpid(), signum)
        time.sleep(5)  # the handler raises before this ends

    documents.write_reports = write_then_signal
    sys.argv = ["rebound", *sys.argv[3:]]
    from reboundfit.cli.app import main
    main()
    """
)


def _default_stop_signals() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_each_signal_removes_the_temporary_folder_stops_children_and_keeps_the_old_report(tmp_path, signame):
    # The signal arrives with the report written into the temporary folder and two children running:
    # the exit is 128 + N, the children are gone, the previous report is untouched, nothing is left.
    signum = getattr(signal, signame)
    f = tmp_path / "c.csv"
    f.write_text(GOOD)
    out = made_by_rebound(tmp_path / "o", files=("previous.txt",))
    before = sorted(p.name for p in out.iterdir())
    info = tmp_path / "info.json"
    args = [str(info), str(signum), "fit", str(f), "--out", str(out), "--force", "--no-plots"]
    cmd = [sys.executable, "-c", _SIGNAL_SCRIPT, *args]
    # The child starts with the signal's default disposition: under nohup (or as a background job) the test
    # runner inherits SIGHUP (SIGINT) ignored, and the CLI rightly leaves an ignored signal ignored.
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path, preexec_fn=_default_stop_signals)
    assert r.returncode == 128 + signum, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip() == f"error: stopped by {signame}"
    seen = json.loads(info.read_text())
    assert Path(seen["tmp"]).name.startswith(".o.rebound-tmp-") and not Path(seen["tmp"]).exists()
    assert sorted(p.name for p in out.iterdir()) == before and (out / "previous.txt").read_text() == "ours"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv", "info.json", "o"]
    assert len(seen["kids"]) >= 2
    for pid in seen["kids"]:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_a_temporary_folder_left_by_sigkill_is_removed_by_the_next_run(tmp_path):
    out = tmp_path / "o"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".o.rebound-tmp-{pid}-abcd1234"
    stale.mkdir()
    (stale / ".rebound-tmp").write_text(f"{pid}\n")
    (stale / "report.md").write_text("half")
    lookalike = tmp_path / f".o.rebound-tmp-{pid}-ffff0000"  # no marker: not ours, kept
    lookalike.mkdir()
    alive = tmp_path / f".o.rebound-tmp-{os.getpid()}-00000000"  # a living owner: kept
    alive.mkdir()
    (alive / ".rebound-tmp").write_text("x")
    made_by_rebound(out)
    assert not stale.exists() and lookalike.exists() and alive.exists()
    assert remove_stale(out) == []


# --- 4. modes follow the umask --------------------------------------------------------------------


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_modes_follow_the_umask_in_fit_simulate_and_predict_plot(run_rebound, tmp_path, monkeypatch, capsys, umask):
    old = os.umask(umask)
    try:
        f = tmp_path / "c.csv"
        f.write_text(GOOD)
        code, _, err = run_rebound(["fit", f, "--out", tmp_path / "fit", "--no-plots"])
        assert code == 0, err
        scene = ROOT / "sample_data" / "scenes" / "hertz_elastic.toml"
        code, _, err = run_rebound(["simulate", scene, "--out", tmp_path / "sim", "--no-progress"])
        assert code == 0, err
        code, _, err = run_rebound(["predict", "--ball", "3", "--plot", tmp_path / "p.svg"])
        assert code == 0, err
    finally:
        os.umask(old)
    dirs, files = 0o777 & ~umask, 0o666 & ~umask
    for folder in (tmp_path / "fit", tmp_path / "sim"):
        assert folder.stat().st_mode & 0o777 == dirs
        for p in folder.rglob("*"):
            assert p.stat().st_mode & 0o777 == (dirs if p.is_dir() else files), p
    assert (tmp_path / "p.svg").stat().st_mode & 0o777 == files


def test_bench_plot_format_is_checked_before_any_work(run_rebound, monkeypatch, capsys, tmp_path):
    for name, words in (("plot.xyz", "'.xyz' is not a figure format"), ("plot", "no extension")):
        code, _, err = run_rebound(["bench", "--quick", "--plot", tmp_path / name])
        assert words in one_error(code, err)
    assert list(tmp_path.iterdir()) == []


def test_predict_plot_refuses_an_existing_file_without_force(run_rebound, tmp_path, monkeypatch, capsys):
    p = tmp_path / "p.png"
    p.write_text("a photo")
    code, _, err = run_rebound(["predict", "--ball", "3", "--plot", p])
    assert "--force" in one_error(code, err) and p.read_text() == "a photo"
    assert [x.name for x in tmp_path.iterdir()] == ["p.png"]


# --- 7. names round trip through csv_write and the reader -----------------------------------------

_UNREADABLE = {"Cc", "Cf", "Zl", "Zp", "Cs"}
names = st.text(
    st.characters(blacklist_categories=tuple(_UNREADABLE)),
    min_size=1,
    max_size=12,
).filter(lambda s: s == s.strip() and s.strip() and s.lower() not in _CATALOG_NAMES)
_CATALOG_NAMES = {f"ball{i}" for i in range(1, 7)} | {f"projectile{i}" for i in range(1, 5)}


def _table(names_):
    n = len(names_)
    obj = np.empty(n, dtype=object)
    obj[:] = names_
    surf = np.empty(n, dtype=object)
    surf[:] = ["clean"] * n
    return SimpleNamespace(
        indenter=obj,
        surface=surf,
        diameter=np.full(n, 4e-3),
        mass=np.full(n, 0.262e-3),
        measured_drop_height=np.linspace(0.1, 0.2, n),
        measured_rebound_height=np.linspace(0.02, 0.05, n),
    )


@settings(max_examples=60, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(names, min_size=1, max_size=4, unique_by=lambda s: s.lower()))
def test_odd_names_round_trip_through_the_writer_and_the_reader(tmp_path, names_):
    from reboundfit.catalog import lookup

    names_ = [n for n in names_ if lookup(n) is None] or ["#2 steel"]
    path = tmp_path / "drops.csv"
    write_drops_csv(path, _table(names_))
    camp = read_campaign(path)
    assert sorted(set(camp.drops.indenter)) == sorted(set(names_))
    assert len(camp.drops) == len(names_)
    crit = SimpleNamespace(indenter=list(names_), diameter=[4e-3] * len(names_), mass=[0.262e-3] * len(names_))
    crit.measured = [0.08] * len(names_)
    write_critical_csv(tmp_path / "crit.csv", crit)
    camp = read_campaign([path, tmp_path / "crit.csv"])
    assert sorted(camp.critical.indenter) == sorted(names_)


@pytest.mark.parametrize("name", ["#2 steel", 'a "quoted", name', "α, β; γ", " padded "])
def test_named_odd_names_are_read_back_whole(tmp_path, name):
    write_drops_csv(tmp_path / "d.csv", _table([name]))
    assert list(read_campaign(tmp_path / "d.csv").drops.indenter) == [name.strip()]


@pytest.mark.parametrize("name", ["bad\rname", "bad\u2028name", "bad\u0085name", "bad\x07name"])
def test_names_with_line_separators_or_control_characters_are_refused_with_the_name(tmp_path, name):
    write_drops_csv(tmp_path / "d.csv", _table([name]))
    with pytest.raises(InputError) as info:
        read_campaign(tmp_path / "d.csv")
    msg = str(info.value)
    assert "\n" not in msg and "bad" in msg and "name" in msg


def test_the_writer_matches_the_bundled_sample_byte_for_byte(tmp_path):
    from reboundfit.simulation.runner import simulate_scene
    from reboundfit.simulation.scene import load_scene

    sample = ROOT / "sample_data" / "synthetic_paper_campaign"
    result = simulate_scene(load_scene(sample / "scene.toml"))
    write_drops_csv(tmp_path / "drops.csv", result.drops)
    write_critical_csv(tmp_path / "critical_heights.csv", result.critical)
    for name in ("drops.csv", "critical_heights.csv"):
        assert (tmp_path / name).read_bytes() == (sample / name).read_bytes(), name


def test_the_portable_no_replace_fallback_claims_the_name_with_mkdir(tmp_path, monkeypatch):
    from reboundfit import outputs

    monkeypatch.setattr(outputs, "_RENAMEAT2", None)
    made_by_rebound(tmp_path / "o", files=("one.txt",))
    with pytest.raises(OutputRefused, match="appeared"):
        with atomic_output_dir(tmp_path / "p") as tmp:
            (tmp / "x").write_text("mine")
            made_by_rebound(tmp_path / "p", files=("theirs.txt",))
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == [MANIFEST_NAME, "theirs.txt"]
    made_by_rebound(tmp_path / "o", files=("two.txt",), force=True)
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [MANIFEST_NAME, "two.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "p"]


def test_simulate_refuses_an_out_that_holds_its_scene(run_rebound, tmp_path, monkeypatch, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text((ROOT / "sample_data" / "scenes" / "hertz_elastic.toml").read_text())
    for extra in ([], ["--force"]):
        code, _, err = run_rebound(["simulate", scene, "--out", tmp_path, *extra])
        assert "input file" in one_error(code, err)
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]


def test_a_report_moved_away_by_a_killed_forced_run_is_put_back(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    made_by_rebound(tmp_path / "keep", files=("old.txt",))
    trash = tmp_path / f".o.rebound-trash-{int(dead.stdout)}-00c0ffee"
    (tmp_path / "keep").rename(trash)  # as a SIGKILL between the two renames of a forced run leaves it
    remove_stale(tmp_path / "o")
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [MANIFEST_NAME, "old.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_a_plot_temporary_left_by_sigkill_is_removed_by_the_next_plot(tmp_path):
    from reboundfit.cli.common import write_atomic

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".p.rebound-tmp-{int(dead.stdout)}-0badf00d.png"
    stale.write_bytes(b"half a png")
    other = tmp_path / ".p.rebound-tmp-notapid.png"
    other.write_bytes(b"kept")
    write_atomic(tmp_path / "p.png", lambda tmp: tmp.write_bytes(b"png"))
    assert sorted(p.name for p in tmp_path.iterdir()) == [".p.rebound-tmp-notapid.png", "p.png"]
