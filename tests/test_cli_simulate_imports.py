"""What ``rebound simulate`` loads (issue 24 item 1): the dynamics scene needs numpy, not the heavy libraries.

A whole ``rebound simulate`` process is about 0.4 s of imports and set-up before its first drop, so
the modules a scene does not use stay unloaded: scipy, pandas, matplotlib and lmfit on every
``method = "auto"`` scene, the output writer without ``--out``, the closed form and the campaign
reader on a dynamics scene, numpy.random on a scene that draws no noise.
"""

from __future__ import annotations

import subprocess
import sys

SCENE = """[rubber]
young_modulus = 0.89e6
poisson = 0.5
alpha0 = 0.625

[adhesion]
w = 0.02441
k = 1440
n = 0.55

[simulation]
effects = ["bulk_loss", "adhesion"]
{simulation}
{extra}
[[indenter]]
name = "ball3"
surface = "clean"
sweep = {{ from_mm = 60, to_mm = 1000, num = 30, spacing = "log" }}
"""

NOISE = "\n[noise]\nrebound_abs_mm = 0.5\nseed = 4\n"

PROBE = (
    "import sys\nfrom reboundfit.cli.app import main\nsys.argv = ['rebound', 'simulate', *sys.argv[1:]]\n"
    "try:\n    main()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
    "print(' '.join(sorted(sys.modules)), file=sys.stderr)\n"
)

HEAVY = {"scipy", "pandas", "matplotlib", "lmfit", "numba"}
NOT_WITHOUT_OUT = {"reboundfit.outputs", "reboundfit.run.simulate", "reboundfit.report.figures.context"}
NOT_FOR_DYNAMICS = {"reboundfit.simulation.closed_form", "reboundfit.campaign.data", "reboundfit.params"}


DYNAMICS = 'fidelity = "dynamics"\nrtol = 1e-6\n'


def loaded(tmp_path, extra: str = "", *args: str, simulation: str = DYNAMICS) -> set[str]:
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.format(simulation=simulation, extra=extra), encoding="utf-8")
    r = subprocess.run(
        [sys.executable, "-c", PROBE, str(scene), "--no-progress", *args], capture_output=True, text=True, check=True
    )
    return set(r.stderr.split())


def test_a_dynamics_scene_loads_numpy_only(tmp_path):
    mods = loaded(tmp_path)
    assert "numpy" in mods and "reboundfit.simulation.dynamics" in mods  # the probe saw the run
    assert not {m.split(".")[0] for m in mods} & HEAVY
    assert not mods & (NOT_WITHOUT_OUT | NOT_FOR_DYNAMICS), mods & (NOT_WITHOUT_OUT | NOT_FOR_DYNAMICS)
    assert "numpy.random" not in mods  # no noise: no generator


def test_noise_loads_the_generator_and_out_the_writer(tmp_path):
    mods = loaded(tmp_path, NOISE, "--no-plots", "--out", str(tmp_path / "out"))
    assert "numpy.random" in mods and "reboundfit.outputs" in mods
    assert (tmp_path / "out" / "drops.csv").is_file()
    assert not {m.split(".")[0] for m in mods} & HEAVY


def test_the_closed_form_still_loads_when_used(tmp_path):
    mods = loaded(tmp_path, simulation='fidelity = "energy-balance"\n')
    assert "reboundfit.simulation.closed_form" in mods and "numpy.random" in mods
