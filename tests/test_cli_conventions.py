"""CLI conventions (issue 11): bare usage, -o/-q/-v, stdin CSV, help examples, hints, completion,
--json writing nothing, honest progress; and the lazy command registration (issue 10)."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reboundfit.cli.app import COMMANDS, app, command_of, register_commands
from reboundfit.cli.console import ProgressCounter

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "sample_data" / "synthetic_paper_campaign"
DROPS = CAMPAIGN / "drops.csv"


def error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning: ")]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


# -- bare rebound, help, examples ----------------------------------------------------------------


def test_bare_rebound_prints_usage_and_every_command(run_rebound, capsys, monkeypatch):
    code, out, err = run_rebound([])
    assert code == 0 and err == ""
    assert out.startswith("Usage: rebound")
    for name in COMMANDS:
        assert f"  {name} " in out


def test_every_command_help_has_an_example():
    runner = CliRunner()
    register_commands()
    for name in COMMANDS:
        r = runner.invoke(app, [name, "--help"], prog_name="rebound")
        assert r.exit_code == 0, r.output
        assert "Example" in r.output and f"rebound {name}" in r.output.split("Example", 1)[1], name


def test_fit_help_lists_the_readers_columns_and_suffixes():
    from reboundfit.campaign.data import CRITICAL_COLUMNS, DROP_COLUMNS
    from reboundfit.campaign.read import _SUFFIXES
    from reboundfit.units import LENGTH_SUFFIXES, MASS_SUFFIXES

    register_commands(["fit"])
    text = CliRunner().invoke(app, ["fit", "--help"], prog_name="rebound").output
    for stem, kind in {**DROP_COLUMNS, **CRITICAL_COLUMNS}.items():
        assert (stem if kind in ("name", "text") else f"{stem}_") in text
    for suffix in [*LENGTH_SUFFIXES, *MASS_SUFFIXES]:
        assert re.search(rf"_{suffix}\b", text), suffix
    assert _SUFFIXES == {"length": LENGTH_SUFFIXES, "mass": MASS_SUFFIXES}  # the reader reads what help shows


# -- usage errors keep a hint ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["fit", "--bogus", "x.csv"], "try `rebound fit --help`"),
        (["fit"], "try `rebound fit --help`"),
        (["predict", "--ball", "three"], "try `rebound predict --help`"),
        (["fitt"], "try `rebound --help`"),
        (["--bogus"], "try `rebound --help`"),
    ],
)
def test_usage_errors_are_one_line_with_a_help_hint(run_rebound, capsys, monkeypatch, args, hint):
    code, _out, err = run_rebound(args)
    assert code == 2
    assert hint in error_line(err)


def test_input_errors_carry_no_usage_hint(run_rebound, capsys, monkeypatch, tmp_path):
    code, _out, err = run_rebound(["fit", tmp_path / "missing.csv"])
    assert code == 2 and "--help" not in error_line(err)


# -- -o, -q, -v, --json ---------------------------------------------------------------------------


def test_short_out_quiet_and_verbose(run_rebound, capsys, monkeypatch, tmp_path):
    out = tmp_path / "r"
    code, stdout, err = run_rebound(["fit", DROPS, "-o", out, "-q", "--no-plots"])
    assert code == 0 and stdout == "" and err == ""
    assert (out / "report.json").is_file()
    code, stdout, err = run_rebound(["-v", "fit", DROPS, "-o", tmp_path / "v", "--no-plots"])
    assert code == 0 and "report written to" in stdout and "timings [s]: read=" in err


def test_quiet_still_shows_errors(run_rebound, capsys, monkeypatch, tmp_path):
    code, stdout, err = run_rebound(["-q", "fit", tmp_path / "missing.csv"])
    assert code == 2 and stdout == "" and "no such file" in error_line(err)


def test_quiet_and_verbose_together_is_refused(run_rebound, capsys, monkeypatch):
    code, _out, err = run_rebound(["fit", str(DROPS), "-q", "-v"])
    assert code == 2 and "not both" in error_line(err)


@pytest.mark.parametrize("command", ["fit", "simulate", "plan"])
def test_every_out_has_a_short_o(command):
    register_commands([command])
    text = CliRunner().invoke(app, [command, "--help"], prog_name="rebound").output
    assert "-o, --out" in text


def test_json_without_out_writes_nothing(run_rebound, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    code, stdout, _err = run_rebound(["fit", DROPS, "--json"])
    assert code == 0 and '"joint_fit"' in stdout
    assert os.listdir(tmp_path) == []


# -- CSV on stdin ---------------------------------------------------------------------------------


def test_dash_reads_the_csv_from_stdin(run_rebound, capsys, monkeypatch, tmp_path):
    code, stdout, _err = run_rebound(["fit", "-", "--json"], stdin=DROPS.read_bytes())
    assert code == 0
    code2, stdout2, _ = run_rebound(["fit", DROPS, "--json"])
    a, b = json.loads(stdout), json.loads(stdout2)
    assert a["files"] == ["-"] and code2 == 0
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        assert a[name] == b[name], name


def test_stdin_errors_name_stdin_row_and_column(run_rebound, capsys, monkeypatch):
    bad = DROPS.read_text().splitlines()
    bad[2] = bad[2].replace(",20,", ",twenty,", 1)
    code, _out, err = run_rebound(["fit", "-"], stdin="\n".join(bad).encode())
    line = error_line(err)
    assert code == 2 and "<stdin>" in line and "row 2" in line and "drop_height_mm" in line


def test_stdin_is_bounded_like_a_file(run_rebound, capsys, monkeypatch):
    monkeypatch.setattr("reboundfit.campaign.read.CSV_LIMIT", 100)
    code, _out, err = run_rebound(["fit", "-"], stdin=DROPS.read_bytes())
    line = error_line(err)
    assert code == 2 and "<stdin>" in line and "limit" in line


def test_stdin_twice_is_refused(run_rebound, capsys, monkeypatch):
    code, _out, err = run_rebound(["fit", "-", "-"], stdin=DROPS.read_bytes())
    assert code == 2 and "twice" in error_line(err)


# -- progress -------------------------------------------------------------------------------------


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_eta_ignores_the_time_before_the_work(monkeypatch):
    clock = [1000.0]
    monkeypatch.setattr("reboundfit.cli.console.time.monotonic", lambda: clock[0])
    counter = ProgressCounter(200, "bootstrap", stream=_Tty())
    clock[0] += 95.0  # imports and reading before the first resample: not part of the rate
    counter.update()
    for _ in range(19):
        clock[0] += 0.005
        counter.update()
    assert counter.eta() == pytest.approx(0.005 * 180, rel=1e-6)  # not 95 s / 20 * 180
    counter.close()
    shown = counter.stream.getvalue()
    assert "20/200" in shown and shown.endswith("\n")


def test_progress_draws_nothing_off_a_terminal_or_when_disabled():
    quiet, pipe = ProgressCounter(5, "x", enabled=False, stream=_Tty()), ProgressCounter(5, "x", stream=io.StringIO())
    for c in (quiet, pipe):
        for _ in range(5):
            c.update()
        c.close()
        assert c.stream.getvalue() == ""


# -- completion and lazy registration -------------------------------------------------------------


def test_completion_script_and_answers():
    code = [sys.executable, "-m", "reboundfit"]
    script = subprocess.run([*code, "completion", "bash"], capture_output=True, text=True, check=True).stdout
    assert "_REBOUND_COMPLETE=complete_bash" in script
    env = {**os.environ, "_REBOUND_COMPLETE": "complete_bash", "COMP_WORDS": "rebound fi", "COMP_CWORD": "1"}
    r = subprocess.run(code, capture_output=True, text=True, env=env)
    assert r.stdout.split() == ["fit"]
    env["COMP_WORDS"], env["COMP_CWORD"] = "rebound fit --no-p", "2"
    assert subprocess.run(code, capture_output=True, text=True, env=env).stdout.split() == ["--no-plots"]


def test_command_of_finds_the_first_argument():
    assert command_of(["-q", "fit", "a.csv"]) == "fit"
    assert command_of(["--help"]) is None and command_of(["--", "fit"]) is None


def test_a_quick_command_loads_only_its_module():
    probe = (
        "import sys\nfrom reboundfit.cli.app import main\nsys.argv = ['rebound', *sys.argv[1:]]\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "print(' '.join(sorted(m for m in sys.modules if m.startswith(('reboundfit.cli.', 'numpy', 'pydantic')))),"
        " file=sys.stderr)\n"
    )
    loaded = subprocess.run([sys.executable, "-c", probe, "catalog"], capture_output=True, text=True).stderr.split()
    assert "reboundfit.cli.predict" in loaded
    assert not any(m.startswith(("numpy", "pydantic")) for m in loaded), loaded
    assert not {"reboundfit.cli.fit", "reboundfit.cli.plan", "reboundfit.cli.simulate"} & set(loaded)
    every = subprocess.run([sys.executable, "-c", probe, "--help"], capture_output=True, text=True).stderr.split()
    assert {f"reboundfit.cli.{m}" for m in COMMANDS.values()} <= set(every)
