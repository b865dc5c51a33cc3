"""Packaging: the CLI stays light; the sdist and the wheel carry what they must, and the wheel works.

The artefacts are built once per module with ``python -m build`` (the sdist, then the wheel from
the sdist, as a user or a package index would), in an isolated build environment.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

HEAVY = ("lmfit", "matplotlib", "pandas", "scipy")


def test_help_imports_no_heavy_library():
    code = f"import sys\nfrom reboundfit.cli import app\nprint(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""


def test_import_reboundfit_is_light():
    code = f"import sys, reboundfit\nprint(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""


def test_help_runs():
    r = subprocess.run([sys.executable, "-m", "reboundfit", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "predict" in r.stdout


def test_every_core_and_cli_subpackage_is_listed_in_packages():
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {"reboundfit.cli"} | {
        ".".join(("reboundfit", *p.parent.relative_to(ROOT / "core").parts)).rstrip(".")
        for p in (ROOT / "core").rglob("__init__.py")
    }
    assert found <= set(conf["packages"]), sorted(found - set(conf["packages"]))


def repo_files(folder: str) -> set[str]:
    """Files of a repository folder, POSIX and relative to the root (no byte code)."""
    return {
        p.relative_to(ROOT).as_posix()
        for p in (ROOT / folder).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """(sdist, wheel, build log), built from the source tree by ``python -m build``."""
    out = tmp_path_factory.mktemp("dist")
    r = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)], capture_output=True, text=True)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    (sdist,) = out.glob("reboundfit-*.tar.gz")
    (wheel,) = out.glob("reboundfit-*.whl")
    return sdist, wheel, r.stdout + r.stderr


@pytest.mark.slow
def test_build_prints_no_setuptools_warning(dists):
    log = dists[2]
    # setuptools frames its warnings in "!!" banners; none is expected (package data are all listed).
    assert not re.search(r"(?i)deprecat|SetuptoolsWarning|^!!$|absent from the `packages`", log, re.M), log[-3000:]


@pytest.mark.slow
def test_wheel_contains_only_reboundfit_and_its_data(dists):
    names = zipfile.ZipFile(dists[1]).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"reboundfit"}
    assert "reboundfit/cli/app.py" in names and "reboundfit/equations/heights.py" in names
    assert "reboundfit/py.typed" in names
    assert {"reboundfit/report/figures/house.mplstyle", "reboundfit/report/figures/paper.mplstyle"} <= set(names)
    shipped = {n.removeprefix("reboundfit/") for n in names if n.startswith("reboundfit/sample_data/")}
    assert shipped == repo_files("sample_data")
    assert (
        "sample_data/synthetic_paper_campaign/drops.csv" in shipped
        and "sample_data/scenes/hertz_elastic.toml" in shipped
    )
    wheel = zipfile.ZipFile(dists[1])
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert "rebound = reboundfit.cli.app:main" in wheel.read(entry[0]).decode()
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


@pytest.mark.slow
def test_wheel_metadata_has_license_expression_and_classifiers(dists):
    wheel = zipfile.ZipFile(dists[1])
    (meta,) = [n for n in wheel.namelist() if n.endswith(".dist-info/METADATA")]
    text = wheel.read(meta).decode()
    headers = text.split("\n\n", 1)[0]
    assert "License-Expression: MIT" in headers
    classifiers = set(re.findall(r"^Classifier: (.+)$", headers, re.M))
    assert {
        "Programming Language :: Python :: 3.11",
        "Topic :: Scientific/Engineering :: Physics",
        "Operating System :: OS Independent",
        "Typing :: Typed",
        "Environment :: Console",
    } <= classifiers
    assert not any(c.startswith("License ::") for c in classifiers)  # the expression says it (PEP 639)
    assert "Requires-Python: >=3.11" in headers


@pytest.mark.slow
def test_sdist_carries_tests_sample_data_benchmarks_and_documents(dists):
    with tarfile.open(dists[0]) as tar:
        names = tar.getnames()
    top = names[0].split("/")[0]
    rel = {n.removeprefix(top + "/") for n in names if n != top}
    for doc in ("LICENSE", "README.md", "CHANGELOG.md", "CONTRIBUTING.md", "pyproject.toml", "MANIFEST.in"):
        assert doc in rel, doc
    for folder in ("tests", "sample_data", "benchmarks", "core", "cli"):
        missing = repo_files(folder) - rel
        assert not missing, f"{folder}: {sorted(missing)}"
    assert not any("__pycache__" in n or n.endswith(".pyc") or n.startswith(".venv") for n in rel)


@pytest.mark.slow
def test_installed_wheel_writes_the_sample_data_and_fits_them_from_any_folder(dists, tmp_path):
    """The README's wheel Quick start, verbatim, in a fresh environment outside the repository."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / ("python.exe" if os.name == "nt" else "python")
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # The dependencies (and pip) come from the test environment; a path in a .pth file is not a site
    # folder, so the test environment's own .pth files (its editable reboundfit) are not read.
    deps = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    (Path(site) / "_test_deps.pth").write_text("\n".join(deps) + "\n")
    r = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(dists[1])],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join([str(bindir), env.get("PATH", "")])
    where = subprocess.run(
        [str(python), "-m", "reboundfit", "--version"], capture_output=True, text=True, cwd=elsewhere, env=env
    )
    assert where.returncode == 0 and where.stdout.startswith("rebound (reboundfit) "), where.stderr
    origin = subprocess.run(
        [str(python), "-c", "import reboundfit.sample_data as m; print(m.__file__)"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=env,
        check=True,
    ).stdout.strip()
    assert Path(origin).is_relative_to(venv), origin  # the wheel's copy, not the source tree's
    styles = subprocess.run(
        [str(python), "-c", "from reboundfit.report.figures.context import style_path as s; print(s('paper'))"],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=env,
        check=True,
    ).stdout.strip()
    assert Path(styles).is_relative_to(venv) and Path(styles).is_file(), styles  # found by importlib.resources

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- quickstart-wheel -->\n```bash\n(.+?)\n```", readme, re.S)
    assert m, "README has no wheel Quick start"
    command = m.group(1).strip().splitlines()[-1]
    assert command.startswith("rebound sample-data demo && rebound fit demo/")
    assert shutil.which("rebound", path=env["PATH"]) == str(bindir / "rebound")
    r = subprocess.run(["bash", "-c", command], capture_output=True, text=True, cwd=elsewhere, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    report = elsewhere / "demo" / "report"
    assert (report / "report.json").is_file() and (report / "report.md").is_file()
    assert (report / "figures" / "fig4_rebound.png").is_file()
    for rel in repo_files("sample_data") - {"sample_data/__init__.py"}:
        copied = elsewhere / "demo" / rel.removeprefix("sample_data/")
        assert copied.read_bytes() == (ROOT / rel).read_bytes(), rel
