"""Seeded temperature series from the closed-form model shifted by WLF (for the tests and the benchmark)."""

from __future__ import annotations

from pathlib import Path

from reboundfit.campaign.data import Campaign
from reboundfit.equations.viscoelastic import celsius_to_kelvin, constants_at, kw_at
from reboundfit.params import PAPER
from reboundfit.simulation.closed_form import synthetic_campaign

#: The truth of the series: temperatures [°C], α0 per temperature, T_ref and T_g [°C] (universal constants).
TEMPS_C = (15.0, 25.0, 35.0, 45.0)
ALPHA0 = (0.58, 0.62, 0.66, 0.70)
T_REF_C = 30.0
T_G_C = -68.0
INDENTERS = ("ball2", "ball4", "ball6")


def truth() -> dict[str, float]:
    """Return the true n, kw_ref [SI], C1 and C2 [K] at T_REF_C."""
    c1, c2 = constants_at(celsius_to_kelvin(T_REF_C), celsius_to_kelvin(T_G_C))
    return {"n": PAPER.n, "kw_ref": PAPER.kw, "c1": c1, "c2": c2}


def series(seed: int, temps_c=TEMPS_C, alpha0=ALPHA0, kw_factor: dict[int, float] | None = None):
    """Return ``[(T [K], Campaign)]``: one synthetic campaign per temperature (``kw_factor`` breaks the shift)."""
    tr = truth()
    out: list[tuple[float, Campaign]] = []
    for i, (t_c, a0) in enumerate(zip(temps_c, alpha0, strict=True)):
        t = celsius_to_kelvin(t_c)
        kw = kw_at(t, tr["kw_ref"], tr["n"], celsius_to_kelvin(T_REF_C), tr["c1"], tr["c2"])
        kw *= (kw_factor or {}).get(i, 1.0)
        p = PAPER.with_(alpha0=a0, kw=kw)
        out.append((t, synthetic_campaign(p, INDENTERS, talc_indenters=("ball4",), seed=1000 * seed + i)))
    return out


def write_series(root: Path, data) -> list[Path]:
    """Write each campaign as a sample folder (drops.csv, critical_heights.csv, fit.toml with temperature_c)."""
    folders = []
    for t, c in data:
        f = root / f"T{t - 273.15:+.0f}"
        f.mkdir(parents=True)
        d = c.drops
        rows = ["indenter,surface,drop_height_mm,rebound_height_mm"]
        rows += [f"{d.indenter[i]},{d.surface[i]},{d.drop_height[i] * 1e3:.6g},{d.rebound_height[i] * 1e3:.6g}"
                 for i in range(len(d.indenter))]  # fmt: skip
        (f / "drops.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        cr = c.critical
        rows = ["indenter,critical_height_mm"] + [
            f"{cr.indenter[i]},{cr.critical_height[i] * 1e3:.6g}" for i in range(len(cr.indenter))
        ]
        (f / "critical_heights.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        (f / "fit.toml").write_text(f"[conditions]\ntemperature_c = {t - 273.15:g}\n", encoding="utf-8")
        folders.append(f)
    return folders
