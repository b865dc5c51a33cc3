"""The tables ``rebound simulate`` produces: every drop (columnar, SI), critical heights, the result."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.catalog import Indenter
from reboundfit.simulation.contact import TimeSeries
from reboundfit.simulation.scene import Scene

if TYPE_CHECKING:
    from reboundfit.campaign.data import Campaign


@dataclass
class DropTable:
    """All simulated drops, one row per drop (columnar, SI).

    Attributes
    ----------
    indenter, surface
        Object arrays of str.
    diameter, mass
        D [m], M [kg].
    release, bounce
        0-based release number and 1-based bounce number of each row.
    drop_height, rebound_height
        Noise-free h and h' [m] (h' = 0 when stuck).
    measured_drop_height, measured_rebound_height
        The values with measurement noise, as written to the CSV [m].
    stuck
        Bool array.
    energy
        Energy name → array [J].
    contact_time, max_penetration, max_contact_radius, impact_speed
        Dynamics only (``None`` for energy-balance); NaN where undefined (stuck).
    """

    indenter: np.ndarray
    surface: np.ndarray
    diameter: np.ndarray
    mass: np.ndarray
    release: np.ndarray
    bounce: np.ndarray
    drop_height: np.ndarray
    rebound_height: np.ndarray
    measured_drop_height: np.ndarray
    measured_rebound_height: np.ndarray
    stuck: np.ndarray
    energy: dict[str, np.ndarray]
    contact_time: np.ndarray | None = None
    max_penetration: np.ndarray | None = None
    max_contact_radius: np.ndarray | None = None
    impact_speed: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.drop_height)

    def to_records(self) -> list[dict[str, Any]]:
        """Return the ``--json`` drop objects (SI; NaN becomes ``None``)."""
        out = []
        keys = list(self.energy)
        for i in range(len(self)):
            rec: dict[str, Any] = {
                "indenter": str(self.indenter[i]),
                "surface": str(self.surface[i]),
                "diameter_m": float(self.diameter[i]),
                "mass_kg": float(self.mass[i]),
                "release": int(self.release[i]),
                "bounce": int(self.bounce[i]),
                "drop_height_m": float(self.drop_height[i]),
                "rebound_height_m": float(self.rebound_height[i]),
                "measured_drop_height_m": float(self.measured_drop_height[i]),
                "measured_rebound_height_m": float(self.measured_rebound_height[i]),
                "stuck": bool(self.stuck[i]),
            }
            if self.contact_time is not None:
                rec["contact_time_s"] = _none_if_nan(self.contact_time[i])
                rec["max_penetration_m"] = _none_if_nan(self.max_penetration[i])  # type: ignore[index]
                rec["max_contact_radius_m"] = _none_if_nan(self.max_contact_radius[i])  # type: ignore[index]
                rec["impact_speed_m_s"] = _none_if_nan(self.impact_speed[i])  # type: ignore[index]
            rec["energy"] = {k: float(self.energy[k][i]) for k in keys}
            out.append(rec)
        return out


@dataclass
class CriticalTable:
    """Critical heights of the scene's indenters.

    Attributes
    ----------
    indenter
        Names.
    diameter, mass
        D [m], M [kg].
    critical_height
        Noise-free h_c [m] (Eq 17 or the dynamics bisection).
    measured
        With the ``[critical_heights]`` noise [m].
    eq17
        Eq 17's h_c with the scene's Hertz constant, for comparison [m].
    method
        ``"Eq 17"`` or ``"dynamics bisection"``.
    """

    indenter: list[str]
    diameter: list[float]
    mass: list[float]
    critical_height: list[float]
    measured: list[float]
    eq17: list[float]
    method: str

    def to_records(self) -> list[dict[str, Any]]:
        """Return the ``--json`` objects (SI)."""
        return [
            {
                "indenter": n,
                "diameter_m": d,
                "mass_kg": m,
                "critical_height_m": hc,
                "measured_critical_height_m": hm,
                "eq17_critical_height_m": e,
                "method": self.method,
            }
            for n, d, m, hc, hm, e in zip(
                self.indenter, self.diameter, self.mass, self.critical_height, self.measured, self.eq17, strict=True
            )
        ]


@dataclass
class SimulationResult:
    """What ``rebound simulate`` produced.

    Attributes
    ----------
    scene
        The scene.
    drops
        Every drop.
    critical
        Measured critical heights (when the scene asks for them).
    series
        Time series of the drop, when the scene is a single dynamics drop.
    """

    scene: Scene
    drops: DropTable
    critical: CriticalTable | None = None
    series: TimeSeries | None = None

    def to_dict(self) -> dict[str, Any]:
        """Return the ``--json`` object: ``{"drops": [...]}`` plus the scene summary and critical heights."""
        out: dict[str, Any] = {
            "scene": self.scene.source,
            "fidelity": self.scene.fidelity,
            "effects": sorted(self.scene.all_effects),
            "drops": self.drops.to_records(),
        }
        if self.critical is not None:
            out["critical_heights"] = self.critical.to_records()
        return out

    def to_campaign(self) -> Campaign:
        """Return the measured campaign as :class:`reboundfit.campaign.data.Campaign` (what ``fit`` reads)."""
        from reboundfit.campaign.data import Campaign, CriticalHeights, Drops  # only here: not on the simulate path

        d = self.drops
        n = len(d)
        drops = Drops(
            d.indenter.copy(),
            d.surface.copy(),
            d.measured_drop_height.copy(),
            d.measured_rebound_height.copy(),
            np.arange(1, n + 1),
            np.full(n, "simulated", dtype=object),
        )
        table = {
            str(name): Indenter(str(name), float(dd), float(m))
            for name, dd, m in zip(d.indenter, d.diameter, d.mass, strict=True)
        }
        if self.critical is None:
            crit = CriticalHeights(np.zeros(0, dtype=object), np.zeros(0))
        else:
            c = self.critical
            crit = CriticalHeights(
                np.array(c.indenter, dtype=object),
                np.array(c.measured),
                np.arange(1, len(c.indenter) + 1),
                np.full(len(c.indenter), "simulated", dtype=object),
            )
            for name, dd, m in zip(c.indenter, c.diameter, c.mass, strict=True):
                table.setdefault(name, Indenter(name, dd, m))
        return Campaign(drops, crit, table)


def assemble_table(releases, parts: list[dict[str, Any]], dynamic: bool = False) -> DropTable:
    """One :class:`DropTable` from per-bounce parts.

    (``release``, ``bounce``, ``h``, ``reb``, ``stuck``, ``energy``, and with ``dynamic`` the contact columns), rows
    ordered by release then bounce.
    """
    release = np.concatenate([p["release"] for p in parts])
    order = np.lexsort((np.concatenate([p["bounce"] for p in parts]), release))

    def col(key: str) -> np.ndarray:
        return np.concatenate([p[key] for p in parts])[order]

    keys = list(parts[0]["energy"])
    energy = {k: np.concatenate([p["energy"][k] for p in parts])[order] for k in keys}
    rel = release[order]
    runs = [releases[i][0] for i in rel]
    table = DropTable(
        indenter=np.array([r.indenter.name for r in runs], dtype=object),
        surface=np.array([r.surface for r in runs], dtype=object),
        diameter=np.array([r.indenter.diameter for r in runs], dtype=float),
        mass=np.array([r.indenter.mass for r in runs], dtype=float),
        release=rel,
        bounce=col("bounce"),
        drop_height=col("h"),
        rebound_height=col("reb"),
        measured_drop_height=col("h").copy(),
        measured_rebound_height=col("reb").copy(),
        stuck=col("stuck").astype(bool),
        energy=energy,
    )
    if dynamic:
        table.contact_time = col("contact_time")
        table.max_penetration = col("max_penetration")
        table.max_contact_radius = col("max_contact_radius")
        table.impact_speed = col("impact_speed")
    return table


def _none_if_nan(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x
