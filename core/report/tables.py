"""Tables of a fit: the two analyses side by side, and the pandas tables of the notebook API.

:func:`parameters_frame` and :func:`indenters_frame` are what :attr:`FitResult.parameters` and
:attr:`FitResult.indenters` return; :func:`fit_html` is the notebook's rich display of a fit.
pandas is imported inside them (``import reboundfit`` stays light).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.fitting.result import TESTER_NAMES, FitResult
from reboundfit.outputs import finite_or_none
from reboundfit.report.format import indenter_order, short_float
from reboundfit.report.json_report import JOINT_NAMES, indenter_rows
from reboundfit.units import PARAMETERS

if TYPE_CHECKING:
    import pandas as pd


#: Rows of :func:`parameters_frame`.
PARAMETER_ROWS: tuple[str, ...] = (*JOINT_NAMES, "n_from_psi", "n_from_beta")
_COLUMNS = ("value", "stderr", "ci_low", "ci_high", "unit", "fitted", "reason")
#: Columns of ``indenters.csv`` (and of :func:`indenters_frame`, whose index is ``indenter``).
INDENTER_COLUMNS: tuple[str, ...] = (
    "indenter",
    "kind",
    "diameter_m",
    "mass_kg",
    "n_talc",
    "n_clean",
    "n_stuck",
    "hc_measured_m",
    "hc_procedure_m",
    "hc_fitted_m",
    "hc_fitted_stderr_m",
    "hc_free_m",
    "hc_free_stderr_m",
    "hc_thornton_ning_m",
    "v_s_thornton_ning_m_s",
    "kw_procedure",
    "residual_rms",
    "hc_fitted_reason",
)


#: Columns of ``heights.csv``: one row per indenter, surface and drop height (the replicate groups).
HEIGHT_COLUMNS: tuple[str, ...] = (
    "indenter",
    "surface",
    "drop_height_mm",
    "impact_speed_m_s",
    "n_drops",
    "n_stuck",
    "rebound_median_mm",
    "rebound_sd_mm",
    "ratio_median",
    "restitution_median",
)


def side_by_side(result: FitResult) -> list[tuple[str, tuple[Any, Any], str]]:
    """``(name, (value, stderr) of the paper's procedure, note)`` for α0, n, ⟨k·w⟩, w, β, ψ, R, e0."""
    p = result.procedure
    n_kw = sum(x[2] is not None for x in p.kw_by_indenter.values())
    return [
        ("alpha0", (p.alpha0.value, p.alpha0.stderr), f" (talc, {p.n_talc} drops)" if p.n_talc else ""),
        ("n", (p.n_assumed, None), " (assumed in Eq 17)"),
        ("kw", (p.kw.value, p.kw.stderr), f" (Eq 17, {n_kw} indenters)" if p.kw.value is not None else ""),
        ("w", (p.w.value, p.w.stderr), ""),
        ("beta", (p.beta.value, p.beta.stderr), " (master curve, Eq 25)" if p.beta.value is not None else ""),
        (
            "psi",
            (p.psi.value, p.psi.stderr),
            f" (Eq 19, {len(p.psi_indenters)} balls)" if p.psi.value is not None else "",
        ),
        *tester_rows(p.alpha0.value, p.alpha0.stderr),
    ]


def tester_rows(a0: float | None, se: float | None) -> list[tuple[str, tuple[Any, Any], str]]:
    """Rows of :func:`side_by_side` for R = 100·α0 [%] and e0 = √α0 [1] (delta-method stderr)."""
    if a0 is None or not (np.isfinite(a0) and a0 > 0):
        return [("resilience_percent", (None, None), ""), ("restitution", (None, None), "")]
    r = (100.0 * a0, None if se is None else 100.0 * se)
    e = (float(np.sqrt(a0)), None if se is None else se / (2.0 * np.sqrt(a0)))
    note = " (from α0)"
    return [("resilience_percent", r, note), ("restitution", e, note)]


def parameter_records(result: FitResult) -> list[dict[str, Any]]:
    """One record per row of :data:`PARAMETER_ROWS` (SI; None where not estimated)."""
    joint = result.joint
    out = []
    for name in JOINT_NAMES:
        p = None if joint is None else joint.parameters.get(name)
        out.append(
            {
                "name": name,
                "value": None if p is None else p.value,
                "stderr": None if p is None else p.stderr,
                "ci_low": None if p is None else p.ci_low,
                "ci_high": None if p is None else p.ci_high,
                "unit": PARAMETERS[name].unit,
                "fitted": joint is not None and (name if name not in TESTER_NAMES else "alpha0") in joint.fitted,
                "reason": None if p is None or p.value is not None else p.reason,
            }
        )
    for name, est in (("n_from_psi", result.procedure.n_from_psi), ("n_from_beta", result.procedure.n_from_beta)):
        out.append(
            {"name": name, "value": est.value, "stderr": est.stderr, "ci_low": None, "ci_high": None, "unit": "1"}
            | {"fitted": False, "reason": None}
        )
    return out


def parameters_frame(result: FitResult) -> pd.DataFrame:
    """Return the parameters as a DataFrame indexed by name.

    Columns value, stderr, ci_low, ci_high, unit, fitted, reason (why a value is empty: ``no_adhesion: ...``,
    ``at_bound: ...``, ``underdetermined: ...``).
    """
    import pandas as pd

    frame = pd.DataFrame.from_records(parameter_records(result), index="name", columns=["name", *_COLUMNS])
    frame.index.name = None
    return frame.astype({"value": float, "stderr": float, "ci_low": float, "ci_high": float, "fitted": bool})


def indenter_records(result: FitResult) -> list[dict[str, Any]]:
    """One record per indenter (report order), the columns of :func:`indenters_frame` (SI; None where unknown).

    ``hc_thornton_ning_m`` and ``v_s_thornton_ning_m_s`` are the peers' elastic-adhesive threshold
    (Thornton & Ning 1998, Γ = w = ⟨k·w⟩/k) beside the paper's h_c; ``hc_fitted_reason`` says why the
    fitted h_c is empty (``no_adhesion: ...``, ``at_bound: ...``).
    """
    rows = []
    for r in indenter_rows(result):
        hc = r["critical_height_m"]
        tn = r["peers"]["thornton_ning"] or {}
        rows.append(
            {
                "indenter": r["indenter"],
                "kind": r["kind"],
                "diameter_m": r["diameter_m"],
                "mass_kg": r["mass_kg"],
                "n_talc": r["n_talc"],
                "n_clean": r["n_clean"],
                "n_stuck": r["n_stuck"],
                "hc_measured_m": hc["measured"],
                "hc_procedure_m": hc["procedure"],
                "hc_fitted_m": hc["fitted"],
                "hc_fitted_stderr_m": hc["fitted_stderr"],
                "hc_free_m": hc["free_fit"],
                "hc_free_stderr_m": hc["free_fit_stderr"],
                "hc_thornton_ning_m": tn.get("critical_height_m"),
                "v_s_thornton_ning_m_s": tn.get("sticking_velocity_m_s"),
                "kw_procedure": r["kw_procedure"],
                "residual_rms": r["residual_rms"],
                "hc_fitted_reason": hc.get("fitted_reason"),
            }
        )
    return rows


def indenters_frame(result: FitResult) -> pd.DataFrame:
    """One row per indenter (report order): kind, D [m], M [kg], counts, critical heights [m], residual rms."""
    import pandas as pd

    frame = pd.DataFrame.from_records(indenter_records(result))
    return frame.set_index("indenter") if len(frame) else frame


def csv_cell(x: Any) -> str:
    """One CSV cell: floats as :func:`~reboundfit.report.format.short_float`, None and non-finite empty."""
    if x is None:
        return ""
    if isinstance(x, bool):
        return "True" if x else "False"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = finite_or_none(x)
        return "" if x is None else short_float(float(x))
    return str(x)


def height_records(result: FitResult) -> list[dict[str, Any]]:
    """One record per indenter, surface and drop height: the testers' per-height table (``heights.csv``).

    Drops are grouped as :func:`~reboundfit.fitting.checks.replicate_groups` groups replicates (same
    indenter and surface, drop heights within its resolution, 0.5 % or 0.5 mm); a drop without a replicate
    is a row of its own.  ``drop_height_mm`` is the group's mean h, ``impact_speed_m_s`` = √(2 g h) (free fall,
    Eq 8).  The rebound statistics are over the drops that bounced (h' > 0); ``n_stuck`` counts the others,
    and they are empty when none bounced (``rebound_sd_mm`` also with one bounce: no spread from one drop).
    ``ratio_median`` is the median h'/h, ``restitution_median`` the median e = √(h'/h) [1].
    """
    from reboundfit.fitting.checks import replicate_groups
    from reboundfit.units import STANDARD_GRAVITY

    d = result.campaign.drops
    if d.drop_height.size == 0:
        return []
    groups = replicate_groups(d.indenter, d.surface, d.drop_height).copy()
    single = groups < 0
    groups[single] = groups.max(initial=-1) + 1 + np.arange(int(single.sum()))
    order = {name: i for i, name in enumerate(indenter_order(result.campaign.indenters))}  # indenter_rows' order
    rows = []
    order_g = np.argsort(groups, kind="stable")  # each group's rows, ascending, without a pass over all rows per group
    for idx in np.split(order_g, np.flatnonzero(np.diff(groups[order_g])) + 1):
        h, hr = d.drop_height[idx], d.rebound_height[idx]
        up = hr[hr > 0]
        ratio = up / h[hr > 0]
        mean_h = float(np.mean(h))
        rows.append(
            {
                "indenter": str(d.indenter[idx[0]]),
                "surface": str(d.surface[idx[0]]),
                "drop_height_mm": mean_h * 1e3,
                "impact_speed_m_s": float(np.sqrt(2.0 * STANDARD_GRAVITY * mean_h)),
                "n_drops": int(idx.size),
                "n_stuck": int(idx.size - up.size),
                "rebound_median_mm": float(np.median(up)) * 1e3 if up.size else None,
                "rebound_sd_mm": float(np.std(up, ddof=1)) * 1e3 if up.size > 1 else None,
                "ratio_median": float(np.median(ratio)) if up.size else None,
                "restitution_median": float(np.median(np.sqrt(ratio))) if up.size else None,
            }
        )
    surf = {"talc": 0, "clean": 1}
    return sorted(rows, key=lambda r: (order.get(r["indenter"], len(order)), surf[r["surface"]], r["drop_height_mm"]))


def write_tables(result: FitResult, folder: Path) -> dict[str, Path]:
    """Write ``parameters.csv``, ``indenters.csv`` and ``heights.csv``.

    (the rows of :attr:`FitResult.parameters`, :attr:`FitResult.indenters` and :func:`height_records`, SI unless the
    column names a unit, comma-separated, empty cell = not estimated); return their paths.
    """
    import csv

    out = {}
    for key, records, columns in (
        ("parameters", parameter_records(result), ("name", *_COLUMNS)),
        ("indenters", indenter_records(result), INDENTER_COLUMNS),
        ("heights", height_records(result), HEIGHT_COLUMNS),
    ):
        path = Path(folder) / f"{key}.csv"
        with path.open("w", encoding="utf-8", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(columns)
            w.writerows([csv_cell(r[c]) for c in columns] for r in records)
        out[key] = path
    return out


#: The symbols of :data:`~reboundfit.report.json_report.JOINT_NAMES` in LaTeX math, and their units (plain LaTeX).
TEX_SYMBOLS: dict[str, str] = {
    "alpha0": r"$\alpha_0$",
    "n": r"$n$",
    "kw": r"$\langle k\,w\rangle$",
    "w": r"$w$",
    "beta": r"$\beta$",
    "psi": r"$\psi$",
    "resilience_percent": r"$R$",
    "restitution": r"$e_0$",
}
TEX_UNITS: dict[str, str] = {
    "1": "1",
    "J m^-(2+n) s^n": r"J\,m$^{-(2+n)}$\,s$^{n}$",
    "J m^-2": r"J\,m$^{-2}$",
    "%": r"\%",
}
#: The file's name in a report folder.
PARAMETERS_TEX = "parameters.tex"


def tex_text(text: str) -> str:
    """Plain text (a message) safe in LaTeX: its special characters escaped, line breaks as spaces."""
    table = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_"}
    table |= {"{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}
    return "".join(table.get(c, c) for c in " ".join(str(text).split()))


def tex_number(text: str) -> str:
    r"""Return a number as :mod:`~reboundfit.report.format` prints it, in LaTeX (``1.2e+05`` → ``1.2\times10^{5}``)."""
    import re

    def power(m: re.Match[str]) -> str:
        return rf"{m.group(1)}\times10^{{{int(m.group(2))}}}"

    return re.sub(r"(-?[0-9.]+)e([+-][0-9]+)", power, text).replace("±", r"\pm")


def parameters_tex(result: FitResult) -> str:
    r"""Return ``parameters.tex``.

    The joint fit's parameters as a booktabs ``tabular`` (symbols, units, value ± stderr rounded as in report.md by
    :func:`~reboundfit.report.format.format_pm`, the 95 % interval to 4 significant digits as
    :func:`~reboundfit.report.format.fmt_g`).

    A value the fit did not estimate is "---" with a footnote that says why; a value held by the user is
    marked "held" (it has no standard error).  ``\\input{parameters.tex}`` inside a ``table`` float, with
    ``\\usepackage{booktabs}``.
    """
    from reboundfit.provenance import version
    from reboundfit.report.format import fmt_g, format_pm

    joint = result.joint
    rows: list[str] = []
    notes: dict[str, str] = {}
    why_null = (
        f"the joint fit could not run ({result.joint_error})"
        if joint is None
        else "not determined by the data (see the warnings in report.md)"
    )
    for rec in parameter_records(result)[: len(TEX_SYMBOLS)]:
        name, value, se = rec["name"], rec["value"], rec["stderr"]
        if finite_or_none(value) is None:
            notes.setdefault("a", why_null)
            cell, ci = r"---\textsuperscript{a}", "---"
        else:
            cell = f"${tex_number(format_pm(value, se))}$"
            if se is None:
                held = joint is not None and ("alpha0" if name in TESTER_NAMES else name) in joint.fixed
                key = "b" if held else "c"
                notes.setdefault(key, "held at the value given, not fitted" if held else "no standard error")
                cell += rf"\textsuperscript{{{key}}}"
            lo, hi = rec["ci_low"], rec["ci_high"]
            ci = (
                f"$[{tex_number(fmt_g(lo))}, {tex_number(fmt_g(hi))}]$"
                if finite_or_none(lo) is not None and finite_or_none(hi) is not None
                else "---"
            )
        rows.append(f"{TEX_SYMBOLS[name]} & {TEX_UNITS.get(rec['unit'], rec['unit'])} & {cell} & {ci} \\\\")
    method = "—" if joint is None else joint.interval_method
    L = [
        f"% parameters.tex: written by reboundfit {version()} (rebound fit); needs \\usepackage{{booktabs}}.",
        f"% The joint fit (Eqs 17, 22); 95 % intervals: {method}.  Values as report.md rounds them.",
        r"\begin{tabular}{llll}",
        r"\toprule",
        r"Quantity & Unit & Value $\pm$ s.e. & 95\,\% interval \\",
        r"\midrule",
        *rows,
        r"\bottomrule",
    ]
    for k, v in sorted(notes.items()):
        L.append(rf"\multicolumn{{4}}{{l}}{{\footnotesize \textsuperscript{{{k}}}{tex_text(v)}}} \\")
    L.append(r"\end{tabular}")
    return "\n".join(L) + "\n"


def write_parameters_tex(result: FitResult, folder: Path) -> Path:
    """Write :func:`parameters_tex` to ``folder/parameters.tex``; its path."""
    path = Path(folder) / PARAMETERS_TEX
    path.write_text(parameters_tex(result), encoding="utf-8")
    return path
