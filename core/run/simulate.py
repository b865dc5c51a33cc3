"""What ``rebound simulate --out`` writes: the campaign CSVs, the scene, a columnar simulation.json.

``simulation.json`` holds the scene summary, the critical heights and every drop as *columns*
(``"drops": {"count": N, "columns": {name: [...]}, "energy": {name: [...]}}``, SI units, NaN as
``null``, floats to 12 significant digits), one line per column: writing it costs one string
formatting per column, not a dict per drop.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from reboundfit.campaign.data import write_critical_csv, write_drops_csv
from reboundfit.outputs import json_safe
from reboundfit.report.figures.context import save_figure
from reboundfit.report.figures.simulation import timeseries_figure
from reboundfit.simulation.contact import TimeSeries
from reboundfit.simulation.runner import SimulationResult

#: simulation.json format version (2: columnar drops).
FORMAT_VERSION = 2


def drop_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """Return the per-drop columns of simulation.json (SI), in order, without the energies.

    An indenter's diameter and mass are in the ``"indenters"`` table, not repeated per drop.
    """
    d = result.drops
    cols: dict[str, np.ndarray] = {
        "indenter": d.indenter,
        "surface": d.surface,
        "release": d.release,
        "bounce": d.bounce,
        "drop_height_m": d.drop_height,
        "rebound_height_m": d.rebound_height,
        "measured_drop_height_m": d.measured_drop_height,
        "measured_rebound_height_m": d.measured_rebound_height,
        "stuck": d.stuck,
    }
    for key, arr in (
        ("contact_time_s", d.contact_time),
        ("max_penetration_m", d.max_penetration),
        ("max_contact_radius_m", d.max_contact_radius),
        ("impact_speed_m_s", d.impact_speed),
    ):
        if arr is not None:
            cols[key] = arr
    return cols


def _column_json(values: np.ndarray) -> str:
    """One column as a JSON array on one line: floats to 12 significant digits, non-finite as ``null``."""
    if values.size > 1 and values.dtype.kind in "fiub" and (values == values[0]).all():
        one = _column_json(values[:1])[1:-1]  # a constant column (zeros, one indenter): no formatting per drop
        return "[" + ",".join([one] * values.size) + "]"
    if values.dtype.kind == "f":
        if np.isfinite(values).all():
            return "[" + ("%.12g," * values.size)[:-1] % tuple(values.tolist()) + "]" if values.size else "[]"
        return json.dumps([float(f"{x:.12g}") if math.isfinite(x) else None for x in values.tolist()])
    if values.dtype.kind == "O":
        return json.dumps([str(x) for x in values.tolist()], ensure_ascii=False)
    return json.dumps(values.tolist())


def _block(columns: dict[str, np.ndarray], indent: str) -> str:
    rows = [f"{indent}{json.dumps(k)}: {_column_json(np.asarray(v))}" for k, v in columns.items()]
    return "{\n" + ",\n".join(rows) + "\n" + indent[:-2] + "}"


def _indenters(result: SimulationResult) -> dict[str, dict[str, float]]:
    d = result.drops
    out: dict[str, dict[str, float]] = {}
    first = np.unique(d.indenter.astype(str), return_index=True)[1]
    for i in sorted(first):
        out[str(d.indenter[i])] = {"diameter_m": float(d.diameter[i]), "mass_kg": float(d.mass[i])}
    return out


def simulation_json(result: SimulationResult) -> str:
    """Return the text of simulation.json (columnar drops)."""
    s = result.scene
    head = {
        "format": FORMAT_VERSION,
        "scene": s.source,
        "fidelity": s.fidelity,
        "effects": sorted(s.all_effects),
        "indenters": _indenters(result),
    }
    parts = [f"  {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)}" for k, v in head.items()]
    drops = (
        '  "drops": {\n'
        f'    "count": {len(result.drops)},\n'
        f'    "columns": {_block(drop_columns(result), " " * 6)},\n'
        f'    "energy": {_block(result.drops.energy, " " * 6)}\n'
        "  }"
    )
    parts.append(drops)
    if result.critical is not None:
        crit = json.dumps(json_safe(result.critical.to_records()), indent=2, ensure_ascii=False)
        parts.append('  "critical_heights": ' + crit.replace("\n", "\n  "))
    return "{\n" + ",\n".join(parts) + "\n}\n"


def write_timeseries_csv(path: str | Path, series: TimeSeries) -> None:
    """Write the time series of a single drop (SI columns, plus the phase of each row)."""
    cols = series.columns
    keys = list(cols)
    lines = [",".join(["phase", *keys])]
    for i, phase in enumerate(series.phase):
        lines.append(",".join([phase, *(f"{cols[k][i]:.12g}" for k in keys)]))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_simulation(
    result: SimulationResult, folder: str | Path, scene_file: str | Path | None = None, plots: bool = True
) -> list[str]:
    """Write everything ``--out`` holds into ``folder`` (an existing, empty temporary folder).

    Parameters
    ----------
    result
        The simulation.
    folder
        Where to write (the caller moves it into place atomically).
    scene_file
        The scene, copied as scene.toml.
    plots
        Also plot the time series of a single dynamics drop (PNG and SVG).

    Returns
    -------
    names
        The file names written, in order.
    """
    folder = Path(folder)
    names = ["drops.csv"]
    write_drops_csv(folder / "drops.csv", result.drops)
    if result.critical is not None:
        write_critical_csv(folder / "critical_heights.csv", result.critical)
        names.append("critical_heights.csv")
    if scene_file is not None:
        shutil.copyfile(scene_file, folder / "scene.toml")
        names.append("scene.toml")
    temperature = result.scene.rubber.temperature
    if temperature is not None:  # a sample folder of a temperature series (rebound fit --temperature-series)
        (folder / "fit.toml").write_text(f"[conditions]\ntemperature_c = {temperature - 273.15:.6g}\n", "utf-8")
        names.append("fit.toml")
    (folder / "simulation.json").write_text(simulation_json(result), encoding="utf-8")
    names.append("simulation.json")
    if result.series is not None:
        write_timeseries_csv(folder / "timeseries.csv", result.series)
        names.append("timeseries.csv")
        if plots:
            names += _timeseries_plots(result, folder)
    return names


def _timeseries_plots(result: SimulationResult, folder: Path) -> list[str]:
    d = result.drops
    title = (
        f"{d.indenter[0]} on {d.surface[0]} rubber, h = {d.drop_height[0] * 1e3:.4g} mm, "
        f"h' = {d.rebound_height[0] * 1e3:.4g} mm"
    )
    assert result.series is not None
    paths = save_figure(timeseries_figure(result.series, title), folder / "timeseries.png", formats=("png", "svg"))
    return [p.name for p in paths]
