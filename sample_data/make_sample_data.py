"""Write the SYNTHETIC sample campaign of sample_data/ from the paper's parameters (closed form).

    .venv/bin/python sample_data/make_sample_data.py            # rewrites the two CSV files

The data are synthetic: drawn from the paper's energy-balance model (Eq 17 for h_c, Eq 22 for h')
with the paper's natural rubber (E = 0.89 MPa, ν = 0.5, α0 = 0.625, n = 0.55, k = 1440,
⟨k·w⟩ = 35.15 J m^-2.55 s^0.55) and Table I's ten indenters, plus measurement noise:

* rebound heights: Gaussian, σ = sqrt((1 mm)² + (3 % h')²) (a video reading), kept in (0, h),
  recorded to 0.1 mm;
* stuck or not: the ball sticks when h <= h_c·exp(0.03 ε) (drop-to-drop scatter of the threshold);
* measured critical heights: h_c·exp(0.03 ε), recorded to 0.1 mm;
* drop heights: the round release altitudes a lab would use, exact.

Fixed seed, so the files are reproducible byte for byte.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from reboundfit.catalog import CATALOG
from reboundfit.heights import rebound_height
from reboundfit.model import indenter_critical_height
from reboundfit.params import PAPER

SEED = 19950201
HERE = Path(__file__).resolve().parent
#: Release altitudes available on the rig [mm].
HEIGHTS_MM = (5, 7, 10, 15, 20, 30, 40, 50, 70, 100, 150, 200, 300, 400, 500, 700, 1000, 1500, 2000)
TALC = {"ball3": (20, 50, 100, 200, 300, 500, 700, 1000), "ball6": (20, 50, 100, 200, 300, 500, 700, 1000)}
REPEATS = 2
SIGMA_ABS, SIGMA_REL, SIGMA_HC = 1e-3, 0.03, 0.03
HEADER = (
    "# SYNTHETIC data (not measurements): the paper's model and parameters with realistic noise;\n"
    "# made by sample_data/make_sample_data.py (seed {seed}); see sample_data/README.md\n"
)


def _rebound(rng: np.random.Generator, mean: float, h: float) -> float:
    sigma = math.hypot(SIGMA_ABS, SIGMA_REL * mean)
    for _ in range(1000):
        y = mean + sigma * rng.standard_normal()
        if 0.0 < y < h:
            return y
    return mean  # pragma: no cover


def main() -> None:
    rng = np.random.default_rng(SEED)
    p = PAPER
    drops = ["indenter,diameter_mm,mass_g,surface,drop_height_mm,rebound_height_mm"]
    for name, heights in TALC.items():
        for h_mm in heights:
            for _ in range(REPEATS):
                h = h_mm * 1e-3
                y = _rebound(rng, p.alpha0 * h, h)
                drops.append(f"{name},,,talc,{h_mm},{y * 1e3:.1f}")
    critical = ["indenter,diameter_mm,mass_g,critical_height_mm"]
    for name, ind in CATALOG.items():
        hc = indenter_critical_height(ind, p)
        chosen = [x for x in HEIGHTS_MM if 0.45 * hc <= x * 1e-3 <= 25 * hc]
        for h_mm in chosen:
            h = h_mm * 1e-3
            for _ in range(REPEATS):
                if h <= hc * math.exp(SIGMA_HC * rng.standard_normal()):
                    y = 0.0
                else:
                    y = _rebound(rng, float(rebound_height(h, hc, p.alpha0, p.n)), h)
                drops.append(f"{name},,,clean,{h_mm},{y * 1e3:.1f}")
        critical.append(f"{name},,,{hc * math.exp(SIGMA_HC * rng.standard_normal()) * 1e3:.1f}")
    head = HEADER.format(seed=SEED)
    (HERE / "paper_campaign_drops.csv").write_text(head + "\n".join(drops) + "\n", encoding="utf-8")
    (HERE / "paper_campaign_critical_heights.csv").write_text(head + "\n".join(critical) + "\n", encoding="utf-8")
    print(f"wrote {len(drops) - 1} drops and {len(critical) - 1} critical heights to {HERE}")


if __name__ == "__main__":
    main()
