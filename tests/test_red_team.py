"""The second red team's cases (issue 20), one case a row, the outcome asserted.

Each row is ``(name, case, expected)``: ``case(env)`` runs the scripted case in a fresh folder and
returns what it ended in — ``"clean error"`` (non-zero exit or a library error, one line, no
traceback), ``"accepted"`` (it did the job), or ``"warned:<code>"`` (accepted, with that warning) —
and the row asserts it.  Cases that need a real file descriptor (``/dev/full``, a file-size limit)
run ``python -m reboundfit`` as a subprocess; the others call the CLI's ``main`` in-process.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from reboundfit.cli.app import main
from reboundfit.diagnostics import ReboundError

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "synthetic_paper_campaign"
DROPS = "indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm\n"
GOOD = DROPS + "ball3,,,talc,100,62\nball3,,,talc,200,125\nball3,,,clean,200,70\nball3,,,clean,100,40\n"


@dataclass
class Env:
    """What a case gets: a fresh folder and the pytest fixtures it may need."""

    tmp: Path
    monkeypatch: pytest.MonkeyPatch
    capsys: pytest.CaptureFixture


def _cli(env: Env, *args: object) -> tuple[int, str, str]:
    env.monkeypatch.setattr(sys, "argv", ["rebound", *map(str, args)])
    with pytest.raises(SystemExit) as exc:
        main()
    out = env.capsys.readouterr()
    return int(exc.value.code or 0), out.out, out.err


def _ended(code: int, err: str, *, want_in_error: str = "") -> str:
    """``clean error`` for a non-zero exit with one ``error:`` line (containing ``want_in_error``)."""
    if code == 0:
        return "accepted"
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("error: ")]
    ok = "Traceback" not in err and len(lines) == 1 and want_in_error in lines[0]
    return "clean error" if ok else f"messy end (exit {code}): {err[-400:]}"


def _subprocess(args: list[str], *, stdout, fsize: int | None = None) -> subprocess.CompletedProcess:
    def limit() -> None:
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run(
        [sys.executable, "-m", "reboundfit", *args],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=limit,
        timeout=300,
        check=False,
    )


# --- 1. no silent truncation ---------------------------------------------------------------------


def fit_json_under_a_file_size_limit(env: Env) -> str:
    out = env.tmp / "result.json"
    with open(out, "w") as f:
        p = _subprocess(["fit", *sorted(map(str, SAMPLE.glob("*.csv"))), "--json", "--no-plots"], stdout=f, fsize=100)
    assert out.stat().st_size <= 100
    return _ended(p.returncode, p.stderr, want_in_error="stdout")


def predict_json_into_dev_full(env: Env) -> str:
    with open("/dev/full", "w") as f:
        p = _subprocess(["predict", "--ball", "3", "--json"], stdout=f)
    return _ended(p.returncode, p.stderr, want_in_error="stdout (/dev/full)")


def fit_help_into_dev_full(env: Env) -> str:
    with open("/dev/full", "w") as f:
        p = _subprocess(["fit", "--help"], stdout=f)
    return _ended(p.returncode, p.stderr, want_in_error="No space left")


def fit_out_under_a_file_size_limit(env: Env) -> str:
    rep = env.tmp / "rep"
    args = ["fit", *sorted(map(str, SAMPLE.glob("*.csv"))), "-o", str(rep), "--no-plots", "-q"]
    p = _subprocess(args, stdout=subprocess.DEVNULL, fsize=2000)
    assert not rep.exists() and not list(env.tmp.glob(".rep.*"))
    return _ended(p.returncode, p.stderr, want_in_error=f"{rep}: File too large")


# --- 2. --force never leaves --out ---------------------------------------------------------------


def planted_manifest_and_link(env: Env) -> str:
    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    victim = env.tmp / "victim"
    victim.mkdir()
    (victim / "thesis.tex").write_text("years of work")
    rep = env.tmp / "rep"
    assert _cli(env, "fit", data, "-o", rep, "--no-plots", "-q")[0] == 0
    (rep / "sub").symlink_to("../victim")
    manifest = json.loads((rep / ".rebound-manifest.json").read_text())
    manifest["files"] += ["sub", "sub/", "sub/thesis.tex"]
    (rep / ".rebound-manifest.json").write_text(json.dumps(manifest))
    code, _, err = _cli(env, "fit", data, "-o", rep, "--no-plots", "-q", "--force")
    assert (victim / "thesis.tex").read_text() == "years of work"
    return _ended(code, err, want_in_error="did not write")


def manifest_listing_a_changed_file(env: Env) -> str:
    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    rep = env.tmp / "rep"
    assert _cli(env, "fit", data, "-o", rep, "--no-plots", "-q")[0] == 0
    (rep / "report.md").write_text("my own notes, typed over the report")
    code, _, err = _cli(env, "fit", data, "-o", rep, "--no-plots", "-q", "--force")
    assert (rep / "report.md").read_text() == "my own notes, typed over the report"
    return _ended(code, err, want_in_error="report.md")


def write_protected_old_report(env: Env) -> str:
    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    rep = env.tmp / "rep"
    assert _cli(env, "fit", data, "-o", rep, "--no-plots", "-q")[0] == 0
    real_access = os.access

    # As root a chmod a-w folder is still writable: make os.access say what it would say to a user.
    def access(p, mode, **kw):
        return False if Path(p) == rep and mode & os.W_OK else real_access(p, mode, **kw)

    env.monkeypatch.setattr(os, "access", access)
    code, _, err = _cli(env, "fit", data, "-o", rep, "--no-plots", "-q", "--force")
    assert not [p for p in env.tmp.iterdir() if "rebound-trash" in p.name]
    return _ended(code, err, want_in_error="write-protected")


# --- 3. every size has a cap ---------------------------------------------------------------------


def _cap_case(flag_args: list[str], must_say: str) -> Callable[[Env], str]:
    def case(env: Env) -> str:
        def no_alloc(*a, **k):
            raise AssertionError("allocated before the cap was checked")

        env.monkeypatch.setattr("reboundfit.plan.design.plan_campaign", no_alloc, raising=False)
        code, _, err = _cli(env, "plan", "--indenters", "ball3,ball6", *flag_args)
        return _ended(code, err, want_in_error=must_say)

    return case


def _caps() -> list[tuple[str, Callable[[Env], str], str]]:
    from reboundfit.plan.design import MAX_CHECKS, MAX_GRID_POINTS, MAX_PLAN_DROPS

    return [
        ("plan --drops cap+1", _cap_case(["--drops", str(MAX_PLAN_DROPS + 1)], f"{MAX_PLAN_DROPS:,}"), "clean error"),
        ("plan --drops 1e9", _cap_case(["--drops", str(10**9)], "repeat the sheet"), "clean error"),
        (
            "plan --grid-points cap+1",
            _cap_case(["--drops", "30", "--grid-points", str(MAX_GRID_POINTS + 1)], f"{MAX_GRID_POINTS:,}"),
            "clean error",
        ),
        (
            "plan --check cap+1",
            _cap_case(["--drops", "30", "--check", str(MAX_CHECKS + 1)], f"{MAX_CHECKS:,}"),
            "clean error",
        ),
    ]


def bootstrap_flag_at_its_cap_plus_one(env: Env) -> str:
    from reboundfit.settings import BOOTSTRAP_CAP

    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    code, _, err = _cli(env, "fit", data, "--json", "--bootstrap", BOOTSTRAP_CAP + 1)
    return _ended(code, err, want_in_error=f"{BOOTSTRAP_CAP:,}")


def bootstrap_config_key_at_its_cap_plus_one(env: Env) -> str:
    from reboundfit.settings import BOOTSTRAP_CAP

    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    config = env.tmp / "fit.toml"
    config.write_text(f"bootstrap = {BOOTSTRAP_CAP + 1}\n")
    code, _, err = _cli(env, "fit", data, "--json", "--config", config)
    return _ended(code, err, want_in_error=f"{BOOTSTRAP_CAP:,}")


def scene_at_its_cap_plus_one(env: Env) -> str:
    from reboundfit.simulation.scene import MAX_DROPS

    scene = env.tmp / "s.toml"
    scene.write_text(
        "[rubber]\nyoung_modulus = 0.89e6\npoisson = 0.5\nalpha0 = 0.625\n"
        '[simulation]\nfidelity = "energy-balance"\neffects = ["bulk_loss"]\n'
        '[[indenter]]\nname = "ball3"\nsurface = "talc"\n'
        f"sweep = {{ from_mm = 10, to_mm = 1000, num = {(MAX_DROPS + 1) // 2 + 1} }}\nrepeats = 2\n"
    )
    code, _, err = _cli(env, "simulate", scene)
    return _ended(code, err, want_in_error=f"{MAX_DROPS:,}")


def _drag_case(density: float, drag_coefficient: float) -> Callable[[Env], str]:
    def case(env: Env) -> str:
        scene = env.tmp / "s.toml"
        scene.write_text(
            "[rubber]\nyoung_modulus = 0.89e6\npoisson = 0.5\nalpha0 = 0.625\n"
            f"[air_drag]\ndensity = {density}\ndrag_coefficient = {drag_coefficient}\n"
            '[simulation]\nfidelity = "dynamics"\neffects = ["bulk_loss", "air_drag"]\n'
            '[[indenter]]\nname = "ball3"\nsurface = "talc"\ndrop_heights_mm = [100]\n'
        )
        code, _, err = _cli(env, "simulate", scene)
        return _ended(code, err, want_in_error="[air_drag]")

    return case


def csv_too_big_for_the_memory(env: Env) -> str:
    import reboundfit.inputs as inputs

    data = env.tmp / "d.csv"
    data.write_text(GOOD + "ball3,,,clean,300,90\n" * 2000)
    # The memory a 250 MB CSV meets on a small machine, scaled to this file: 1 MiB left.
    env.monkeypatch.setattr(inputs, "available_memory", lambda: 2**20)
    code, _, err = _cli(env, "fit", data, "--json")
    return _ended(code, err, want_in_error="of memory")


# --- 4. bounded memory and cost ------------------------------------------------------------------


def bootstrap_chunks_are_bounded(env: Env) -> str:
    from reboundfit.fitting.intervals import bootstrap_chunk

    # 250,000 drops (~450,000 residuals) x 200 resamples: a few resamples at a time, not 200 x 450,000.
    chunk = bootstrap_chunk(450_000, 200)
    small = bootstrap_chunk(300, 1000)
    return "accepted" if 1 <= chunk <= 10 and small == 100 else f"chunk {chunk}, small {small}"


def streamed_bootstrap_is_reproducible(env: Env) -> str:
    import reboundfit.fitting.intervals as iv
    from reboundfit.campaign.read import read_campaign
    from reboundfit.fitting.likelihood import ErrorModel, build_problem

    prob = build_problem(read_campaign(sorted(SAMPLE.glob("*.csv"))), 1.6e6, ErrorModel(), "shared")
    theta = np.array([0.62, 0.55, np.log(35.0)])
    strata = [np.arange(prob.n_obs)]
    args = (prob, theta, np.ones(3, bool), np.array([0.01, 0.05, -10.0]), np.array([1.0, 1.5, 15.0]), strata, 12)
    env.monkeypatch.setattr(iv, "_WEIGHTS_AT_ONCE", 0)  # force the per-chunk draws
    a, _ = iv.bootstrap(*args, seed=3, chunk=5)
    b, _ = iv.bootstrap(*args, seed=3, chunk=5)
    return "accepted" if np.array_equal(a, b) and np.all(np.isfinite(a)) else "not reproducible"


def arrowhead_equals_dense(env: Env) -> str:
    from reboundfit.campaign.read import read_campaign
    from reboundfit.fitting.likelihood import ErrorModel, build_problem
    from reboundfit.fitting.solver import covariance, covariance_diagonal, solve

    prob = build_problem(read_campaign(sorted(SAMPLE.glob("*.csv"))), 1.6e6, ErrorModel(), "free")
    m = len(prob.names)
    th = np.concatenate([[0.62, 0.55], np.full(m, np.log(0.08))])[None, :]
    r, cj = prob.evaluate_compact(th)
    jac = cj.dense()
    g, arrow = cj.normal_equations(r, structured=True)
    dense = np.einsum("bnp,bnq->bpq", jac, jac)
    y = np.random.default_rng(0).standard_normal(g.shape)
    x = arrow.plus_diagonal(np.full(y.shape, 1e-3)).solve(y)
    x_ref = np.linalg.solve(dense + 1e-3 * np.eye(dense.shape[1]), y[:, :, None])[:, :, 0]
    lo, hi = np.r_[0.01, 0.05, np.full(m, -12.0)], np.r_[1.0, 1.5, np.full(m, 3.0)]
    fit = solve(prob, th, np.ones(2 + m, bool), lo, hi)
    cov, _ = covariance(prob, fit.theta[0], np.ones(2 + m, bool))
    var, _ = covariance_diagonal(prob, fit.theta[0], np.ones(2 + m, bool))
    same = (
        np.allclose(arrow.dense(), dense, rtol=1e-12, atol=0)
        and np.allclose(x, x_ref, rtol=1e-9)
        and np.allclose(var, np.diag(cov), rtol=1e-9)
    )
    return "accepted" if same else "arrowhead differs from the dense matrix"


def per_drop_indenter_ids(env: Env) -> str:
    import reboundfit

    rows = [f"d{i},4,0.262,{'talc' if i % 3 == 0 else 'clean'},{100 + i},{40 + i * 0.3:.1f}" for i in range(40)]
    data = env.tmp / "ids.csv"
    data.write_text(DROPS + "\n".join(rows) + "\n")
    from reboundfit.report.json_report import all_warnings

    res = reboundfit.fit(str(data))
    codes = set(all_warnings(res).codes())
    return "warned:indenters_suspect" if "indenters_suspect" in codes else f"accepted without it: {sorted(codes)}"


# --- 6/7. what the API is handed, and nothing silent ---------------------------------------------


def _api(call: Callable[[], object]) -> str:
    try:
        call()
    except ReboundError:
        return "clean error"
    return "accepted"


def predict_ball_numpy_int(env: Env) -> str:
    import reboundfit

    return _api(lambda: reboundfit.predict(ball=np.int64(3)))


def predict_ball_true(env: Env) -> str:
    import reboundfit

    return _api(lambda: reboundfit.predict(ball=True))


def fit_wrong_option_types(env: Env) -> str:
    """Each wrong Python type of an option is the library's own error, naming the option."""
    import numpy as np

    import reboundfit
    from reboundfit.diagnostics import ReboundError

    drops = SAMPLE / "drops.csv"
    bad = (
        {"fix": [1]},
        {"bounds": {"n": 0.5}},
        {"seed": 1.5},
        {"young_modulus": np.array([1e6, 2e6])},
        {"progress": 5},
    )
    for kw in bad:
        try:
            reboundfit.fit([drops], **kw)
        except ReboundError as exc:
            name = next(iter(kw))
            if name not in str(exc):
                return f"{name}: the message does not name it: {exc}"
        else:
            return f"{kw} accepted"
    return "clean error"


def predict_heights_as_text(env: Env) -> str:
    import reboundfit

    return _api(lambda: reboundfit.predict(ball=3, heights_mm="25"))


def params_file_all_keys_misspelt(env: Env) -> str:
    p = env.tmp / "rubber.json"
    p.write_text(json.dumps({"alpah0": 0.7, "young_modulous": 1e6}))
    code, _, err = _cli(env, "predict", "--ball", "3", "--params", p)
    return _ended(code, err, want_in_error="'alpah0' (did you mean 'alpha0'?)")


def params_file_without_a_parameter(env: Env) -> str:
    p = env.tmp / "rubber.json"
    p.write_text(json.dumps({"name": "my rubber"}))
    code, _, err = _cli(env, "predict", "--ball", "3", "--params", p)
    return _ended(code, err, want_in_error="no parameter")


def critical_height_m_holding_mm(env: Env) -> str:
    crit = env.tmp / "crit.csv"
    crit.write_text("indenter,diameter_mm,mass_g,critical_height_m\nball3,,,86.3\n")
    data = env.tmp / "d.csv"
    data.write_text(GOOD)
    code, _, err = _cli(env, "fit", data, crit, "--json", "--no-plots")
    return "warned:unit_suspect" if code == 0 and "critical_height_m" in err and "warning:" in err else f"{code} {err}"


def predict_mass_in_kg_typed_as_g(env: Env) -> str:
    code, _, err = _cli(env, "predict", "--diameter-mm", "4", "--mass-g", "0.000262")
    return "warned:unit_suspect" if code == 0 and "--mass-g" in err and "kg" in err else f"{code} {err}"


CASES: list[tuple[str, Callable[[Env], str], str]] = [
    ("fit --json under a 100-byte file-size limit", fit_json_under_a_file_size_limit, "clean error"),
    ("predict --json > /dev/full", predict_json_into_dev_full, "clean error"),
    ("fit --help > /dev/full", fit_help_into_dev_full, "clean error"),
    ("fit -o under a file-size limit names the folder", fit_out_under_a_file_size_limit, "clean error"),
    ("planted manifest + rep/sub -> ../victim", planted_manifest_and_link, "clean error"),
    ("manifest lists a file changed since", manifest_listing_a_changed_file, "clean error"),
    ("write-protected old report and --force", write_protected_old_report, "clean error"),
    *_caps(),
    ("fit --bootstrap cap+1", bootstrap_flag_at_its_cap_plus_one, "clean error"),
    ("fit.toml bootstrap = cap+1", bootstrap_config_key_at_its_cap_plus_one, "clean error"),
    ("scene at its drop cap + 1", scene_at_its_cap_plus_one, "clean error"),
    ("CSV too big for the memory left", csv_too_big_for_the_memory, "clean error"),
    ("absurd air density", _drag_case(1e6, 0.47), "clean error"),
    ("absurd drag coefficient", _drag_case(1.2, 1000), "clean error"),
    ("bootstrap chunk at 250,000 drops", bootstrap_chunks_are_bounded, "accepted"),
    ("streamed bootstrap reproducible", streamed_bootstrap_is_reproducible, "accepted"),
    ("free-h_c arrowhead = dense normal equations", arrowhead_equals_dense, "accepted"),
    ("a per-drop ID in the indenter column", per_drop_indenter_ids, "warned:indenters_suspect"),
    ("predict(ball=np.int64(3))", predict_ball_numpy_int, "accepted"),
    ("predict(ball=True)", predict_ball_true, "clean error"),
    ("predict(heights_mm='25')", predict_heights_as_text, "clean error"),
    (
        "fit(fix=[...], bounds={'n': 0.5}, seed=1.5, young_modulus=array, progress=5)",
        fit_wrong_option_types,
        "clean error",
    ),
    ("--params with every key misspelt", params_file_all_keys_misspelt, "clean error"),
    ("--params with no parameter", params_file_without_a_parameter, "clean error"),
    ("critical_height_m holding mm values", critical_height_m_holding_mm, "warned:unit_suspect"),
    ("predict --mass-g given in kg", predict_mass_in_kg_typed_as_g, "warned:unit_suspect"),
]


@pytest.mark.parametrize(("name", "case", "expected"), CASES, ids=[c[0] for c in CASES])
def test_red_team_case(name, case, expected, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert case(Env(tmp_path, monkeypatch, capsys)) == expected, name
