"""``rebound sample-data`` and reboundfit.sample: the bundled data, copied without replacing anything."""

import os
import stat
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from reboundfit.diagnostics import ReboundError
from reboundfit.sample import CAMPAIGN, DATA_SUFFIXES, bundled_files, copy_sample_data

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "sample_data"


def repo_data() -> dict[str, bytes]:
    return {
        p.relative_to(DATA).as_posix(): p.read_bytes()
        for p in sorted(DATA.rglob("*"))
        if p.is_file() and p.suffix in DATA_SUFFIXES and "__pycache__" not in p.parts
    }


def listing(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def rebound(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "reboundfit", *args], capture_output=True, text=True, cwd=cwd)


def test_bundled_files_are_the_repository_sample_data():
    bundled = {rel: r.read_bytes() for rel, r in bundled_files().items()}
    assert bundled == repo_data()
    assert {
        "README.md",
        f"{CAMPAIGN}/drops.csv",
        f"{CAMPAIGN}/critical_heights.csv",
        "scenes/paper_campaign.toml",
    } <= set(bundled)
    assert "__init__.py" not in bundled


def test_package_data_globs_cover_every_file_of_sample_data():
    """A new kind of file in sample_data/ must be added to pyproject's package-data (or it is not shipped)."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert conf["package-dir"]["reboundfit.sample_data"] == "sample_data"
    globs = conf["package-data"]
    for p in DATA.rglob("*"):
        if not p.is_file() or "__pycache__" in p.parts or p.name == "__init__.py":
            continue
        rel = p.relative_to(DATA)
        package = ".".join(("reboundfit.sample_data", *rel.parent.parts))
        assert package in conf["packages"], package
        assert any(p.match(g) for g in globs.get(package, [])), f"{rel} matches no package-data glob of {package}"
        assert p.suffix in DATA_SUFFIXES, rel


def test_copy_into_an_absent_folder_writes_every_file_with_umask_modes(tmp_path):
    old = os.umask(0o027)
    try:
        result = copy_sample_data(tmp_path / "a" / "demo")
    finally:
        os.umask(old)
    out = tmp_path / "a" / "demo"
    assert listing(out) == repo_data()
    assert set(result.written) == set(repo_data()) and result.unchanged == ()
    if os.name == "posix":
        assert stat.S_IMODE(out.stat().st_mode) == 0o750
        assert stat.S_IMODE((out / CAMPAIGN).stat().st_mode) == 0o750
        assert stat.S_IMODE((out / CAMPAIGN / "drops.csv").stat().st_mode) == 0o640
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["demo"]  # no temporary folder left


def test_copy_into_an_empty_folder(tmp_path):
    copy_sample_data(tmp_path)
    assert listing(tmp_path) == repo_data()


def test_non_empty_folder_is_refused_without_force_and_left_untouched(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ReboundError, match=r"not empty.*--force"):
        copy_sample_data(tmp_path)
    assert listing(tmp_path) == {"notes.txt": b"mine"}


def test_force_adds_beside_the_users_files_and_keeps_them(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / CAMPAIGN).mkdir()
    (tmp_path / CAMPAIGN / "my_drops.csv").write_text("x")
    copy_sample_data(tmp_path, force=True)
    expected = {**repo_data(), "notes.txt": b"mine", f"{CAMPAIGN}/my_drops.csv": b"x"}
    assert listing(tmp_path) == expected
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # staging folder removed


def test_force_never_replaces_a_file_that_differs(tmp_path):
    copy_sample_data(tmp_path / "d")
    drops = tmp_path / "d" / CAMPAIGN / "drops.csv"
    drops.write_text("edited by the user\n")
    (tmp_path / "d" / "README.md").unlink()
    before = listing(tmp_path / "d")
    with pytest.raises(ReboundError, match=r"drops\.csv: exists and differs"):
        copy_sample_data(tmp_path / "d", force=True)
    assert listing(tmp_path / "d") == before  # nothing written, not even the missing README


def test_a_folder_where_a_sample_file_goes_is_an_error(tmp_path):
    (tmp_path / "README.md").mkdir()
    with pytest.raises(ReboundError, match=r"README\.md: exists and differs"):
        copy_sample_data(tmp_path, force=True)


def test_force_over_an_identical_copy_writes_nothing(tmp_path):
    copy_sample_data(tmp_path)
    mtimes = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    result = copy_sample_data(tmp_path, force=True)
    assert result.written == () and set(result.unchanged) == set(repo_data())
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")} == mtimes


def test_destination_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "demo").write_text("x")
    with pytest.raises(ReboundError, match="not a folder"):
        copy_sample_data(tmp_path / "demo", force=True)


def test_cli_writes_and_then_refuses_with_one_error_line(tmp_path):
    r = rebound("sample-data", "demo", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"wrote {len(repo_data())} files to demo" in r.stdout
    assert "rebound fit demo/synthetic_paper_campaign/*.csv" in r.stdout
    assert listing(tmp_path / "demo") == repo_data()
    again = rebound("sample-data", "demo", cwd=tmp_path)
    assert again.returncode == 2 and again.stdout == ""
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: demo: folder exists and is not empty"), again.stderr
    forced = rebound("sample-data", "demo", "--force", cwd=tmp_path)
    assert forced.returncode == 0 and "already there, identical" in forced.stdout


def test_cli_help_has_an_example_and_states_the_force_rule(tmp_path):
    r = rebound("sample-data", "--help", cwd=tmp_path)
    assert r.returncode == 0
    assert "rebound sample-data demo" in r.stdout
    assert "rebound fit demo/synthetic_paper_campaign/*.csv" in r.stdout
    assert "no file is replaced" in " ".join(r.stdout.split())
    listed = rebound("--help", cwd=tmp_path)
    assert "sample-data" in listed.stdout
