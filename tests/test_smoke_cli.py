"""The command line: help, version, predict's bad-input handling."""

import json
import subprocess
import sys

import pytest


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and "reboundfit" in r.stdout


def test_predict_json_ball3():
    r = run("predict", "--ball", "3", "--json")
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert obj["indenter"]["name"] == "ball3"
    assert obj["indenter"]["diameter_m"] == pytest.approx(4e-3)
    assert 0.05 < obj["critical_height_m"] < 0.12
    assert all({"drop_height_m", "rebound_height_m"} <= set(p) for p in obj["curve"])


@pytest.mark.parametrize(
    "args",
    [
        ["--ball", "11"],
        ["--ball", "0"],
        ["--projectile", "5"],
        ["--mass-g", "0.3"],
        ["--diameter-mm", "-4", "--mass-g", "0.3"],
        ["--diameter-mm", "4", "--mass-g", "0"],
        ["--ball", "3", "--height", "-5"],
        ["--ball", "3", "--height", "0"],
        ["--ball", "3", "--poisson", "0.6"],
        ["--ball", "3", "--poisson", "-1"],
        ["--ball", "3", "--params", "/no/such/file.json"],
        ["--ball", "x"],
    ],
)
def test_predict_bad_input_one_line_exit_2(args):
    r = run("predict", *args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
