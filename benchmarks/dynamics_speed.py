"""Dynamics speed: an adhesive scene of ball 3 (300 drops, --drops 3000 for the target), whole processes.

Compares, in one run and alternating so that both see the same machine load:

``rebound simulate``
    the whole CLI process on the scene (``method = "auto"``: exact phases, all drops integrated
    together; numpy only: numba's import and cache load would cost more than it saves here);
``solve_ivp loop``
    a whole Python process that imports scipy and loops over the same 300 drops with one
    ``solve_ivp`` call per integrated phase (DOP853, the library's solve_ivp formulation of the same
    physics: Hertz loading in z = √x, the exact pinned phase, the receding contact in the Sundman
    time) -- the fastest per-drop solve_ivp loop we know, so the ratio is conservative;
``python -c pass`` / ``import numpy``
    the floor every Python process pays.

It also times the two integrators in one process (no start-up) and checks |Δh'|/h against an
rtol 1e-10 reference.

    python benchmarks/dynamics_speed.py [--repeats 7] [--drops 300]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENE = """[rubber]
young_modulus = 0.89e6
poisson = 0.5
alpha0 = 0.625

[adhesion]
w = 0.02441
k = 1440
n = 0.55

[simulation]
fidelity = "dynamics"
effects = ["bulk_loss", "adhesion"]
rtol = 1e-6
method = "{method}"

[[indenter]]
name = "ball3"
surface = "clean"
sweep = {{ from_mm = 60, to_mm = 1000, num = {drops}, spacing = "log" }}
"""

LOOP = """
import numpy as np
from scipy.integrate import solve_ivp  # noqa: F401
from reboundfit.catalog import CATALOG
from reboundfit.params import PAPER as p
from reboundfit.simulation import dynamics
ind = CATALOG["ball3"]
model = dynamics.DropModel(mass=ind.mass, radius=ind.radius, elastic_constant=p.elastic_constant,
                           alpha0=p.alpha0, adhesion=(p.w, p.k, p.n), rtol=1e-6, method="DOP853")
out = [dynamics.simulate_drop(model, float(h)).rebound_height for h in np.geomspace(0.06, 1.0, {drops})]
"""


def _time(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _in_process(drops: int) -> tuple[float, float, float]:
    """(auto s/drop, DOP853 s/drop, max |Δh'|/h of auto vs DOP853 at rtol 1e-10)."""
    import numpy as np

    from reboundfit.catalog import CATALOG
    from reboundfit.params import PAPER as p
    from reboundfit.simulation import dynamics

    ind = CATALOG["ball3"]

    def model(rtol: float, method: str) -> dynamics.DropModel:
        adh = (p.w, p.k, p.n)
        return dynamics.DropModel(
            mass=ind.mass, radius=ind.radius, elastic_constant=p.elastic_constant, alpha0=p.alpha0,
            adhesion=adh, rtol=rtol, method=method,
        )  # fmt: skip

    hs = [float(h) for h in np.geomspace(0.06, 1.0, drops)]
    fast = model(1e-6, "auto")
    dynamics.simulate_drops([fast] * 10, hs[:10])  # warm-up
    t0 = time.perf_counter()
    got = dynamics.simulate_drops([fast] * drops, hs)
    t_auto = (time.perf_counter() - t0) / drops
    slow = model(1e-6, "DOP853")
    t0 = time.perf_counter()
    for h in hs:
        dynamics.simulate_drop(slow, h)
    t_ivp = (time.perf_counter() - t0) / drops
    ref = model(1e-10, "DOP853")
    err = max(
        abs(got[i].rebound_height - dynamics.simulate_drop(ref, hs[i]).rebound_height) / hs[i]
        for i in range(0, drops, 10)
    )
    return t_auto, t_ivp, err


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--drops", type=int, default=300)
    a = ap.parse_args()
    # Both sides import reboundfit: with PYTHONDONTWRITEBYTECODE set (as on some machines) an editable install
    # would recompile every module in every process (~0.2 s), which a normal install never pays.
    import compileall

    import reboundfit
    import reboundfit.cli

    for pkg in (reboundfit, reboundfit.cli):  # an editable install maps cli/ apart from core/
        compileall.compile_dir(Path(pkg.__file__).parent, quiet=1)
    rebound = shutil.which("rebound") or str(Path(sys.executable).with_name("rebound"))
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.toml"
        scene.write_text(SCENE.format(method="auto", drops=a.drops), encoding="utf-8")
        cases = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
            "rebound simulate (auto)": [rebound, "simulate", str(scene), "--no-progress"],
            "solve_ivp loop (DOP853)": [sys.executable, "-c", LOOP.format(drops=a.drops)],
        }
        load0 = os.getloadavg()
        times: dict[str, list[float]] = {k: [] for k in cases}
        for _ in range(a.repeats):
            for name, cmd in cases.items():
                times[name].append(_time(cmd))
        load1 = os.getloadavg()
    med = {k: statistics.median(v) for k, v in times.items()}
    print(
        f"{a.drops} adhesive drops of ball 3 (bulk_loss + adhesion), rtol 1e-6; whole processes, median of {a.repeats}"
    )
    print(
        "load average before " + " ".join(f"{x:.2f}" for x in load0) + ", after " + " ".join(f"{x:.2f}" for x in load1)
    )
    print(f"{'process':<28} {'median [s]':>10} {'min [s]':>8} {'loop / this':>12} {'per round':>22}")
    base = med["solve_ivp loop (DOP853)"]
    for k, v in med.items():
        per = [b / t for b, t in zip(times["solve_ivp loop (DOP853)"], times[k], strict=True)]
        print(f"{k:<28} {v:10.3f} {min(times[k]):8.3f} {base / v:12.2f} {min(per):10.2f} - {max(per):.2f}")
    floor = med["python -c 'import numpy'"]
    print(
        f"minus the numpy floor: rebound simulate {med['rebound simulate (auto)'] - floor:.3f} s, "
        f"loop {base - floor:.3f} s -> {(base - floor) / (med['rebound simulate (auto)'] - floor):.1f}x"
    )
    t_auto, t_ivp, err = _in_process(a.drops)
    print("")
    print(
        f"in one process: auto {t_auto * 1e6:.0f} µs/drop, "
        f"DOP853 loop {t_ivp * 1e6:.0f} µs/drop ({t_ivp / t_auto:.1f}x)"
    )
    print(f"accuracy of auto at rtol 1e-6: max |Δh'|/h = {err:.1e} against DOP853 rtol 1e-10 (goal 1e-5)")


if __name__ == "__main__":
    main()
