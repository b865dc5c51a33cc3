"""``report.json``: the report object of a fit, for a pipeline (SI, no NaN).

Its top-level ``alpha0, n, kw, w, beta, psi`` come from the joint fit (analysis B), ``n_from_psi``
and ``n_from_beta`` from the paper's procedure (analysis A), each an object ``{"value", "stderr",
...}`` (``null`` when the joint fit could not estimate it).  With ``young_modulus``, ``poisson`` and
``k`` it is a parameter set that :func:`reboundfit.params.load_parameters` reads, so ``rebound
predict --params report.json`` predicts with the fitted rubber (it refuses a report with a ``null``
α0, n or ⟨k·w⟩ unless told what to assume).  ``null_reasons`` says why each null parameter is null
(``no_adhesion: ...``, ``at_bound: ...``, ``underdetermined: ...``) and ``adhesion`` holds the verdict
of the adhesion test (:class:`reboundfit.fitting.result.AdhesionTest`); each indenter's
``critical_height_m.fitted_reason`` and ``peers.reason`` say why its fitted h_c and the Thornton–Ning
figures are null.  Units are the SI strings of :data:`reboundfit.units.PARAMETERS`.
``warnings`` is a list of ``{"code", "message"}`` objects (:mod:`reboundfit.diagnostics`), each once.
The joint fit's per-observation residuals are in ``residuals.csv`` beside it
(:mod:`reboundfit.report.json_report`); ``joint_fit.residuals`` names that file, its row count and
columns.

``residuals.csv``: the joint fit's residual of every observation, one row each (SI).

Columns (:data:`RESIDUAL_COLUMNS`): ``block`` (``talc``, ``clean``, ``stuck`` or ``critical``),
``indenter``, ``source`` (the input file) and ``row`` (its 1-based data row), ``drop_height_m``
(h [m]; empty for a critical height), ``value_m`` (data − model [m]; for ``stuck`` rows h − h_c) and
``normalized`` (the residual over its σ; for ``stuck`` rows the censoring residual
sqrt(−2 ln Φ) ≥ 0).  An empty cell is a value that is not defined or not finite.  Floats are
written rounded to 15 significant digits (:func:`~reboundfit.report.format.short_float`).  This
replaces the per-observation list that ``report.json`` used to hold: at 10^5–10^6 drops that list was
tens of megabytes of indented JSON.
"""

from __future__ import annotations

import csv
import io
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from reboundfit.campaign.data import Campaign, rows_by_name
from reboundfit.diagnostics import Diagnostic, DiagnosticLog
from reboundfit.equations.model import indenter_critical_height
from reboundfit.fitting.prediction import thornton_ning
from reboundfit.fitting.procedure import geometric_mean
from reboundfit.fitting.result import TESTER_NAMES, FitResult
from reboundfit.outputs import finite_or_none, json_safe
from reboundfit.provenance import version
from reboundfit.report.format import indenter_order, short_float
from reboundfit.units import PARAMETERS

if TYPE_CHECKING:
    from reboundfit.fitting.result import JointFit

#: The file's name in a report folder.
RESIDUALS_FILE = "residuals.csv"
#: Its columns, in order.
RESIDUAL_COLUMNS: tuple[str, ...] = ("block", "indenter", "source", "row", "drop_height_m", "value_m", "normalized")


#: Rows formatted at a time: bounds the memory of the text (one str per cell) on big campaigns.
_CHUNK = 50_000


def write_residuals(joint: JointFit, path: str | Path) -> int:
    """Write ``joint.residuals`` to ``path`` as CSV; return the number of rows.

    The text is what ``csv.writer`` writes for the rows of :class:`~reboundfit.fitting.result.Residual`
    (floats as :func:`~reboundfit.report.format.short_float`, ``None`` as an empty cell, names quoted
    when they need it), made a column at a time: per-row writing was most of the time of writing a big
    campaign's report.
    """
    res = joint.residuals
    with open(path, "w", encoding="utf-8", newline="") as f:
        csv.writer(f, lineterminator="\n").writerow(RESIDUAL_COLUMNS)
        for start in range(0, len(res), _CHUNK):
            k = slice(start, start + _CHUNK)
            cells = (
                _text_cells(res.block[k]),
                _text_cells(res.indenter[k]),
                _text_cells(res.source[k]),
                map(str, res.row[k].tolist()),
                _float_cells(res.drop_height_m[k], repeats=True),
                _float_cells(res.value_m[k]),
                _float_cells(res.normalized[k]),
            )
            f.write("\n".join(map(",".join, zip(*cells, strict=True))) + "\n")
    return len(res)


def _text_cells(values: np.ndarray) -> list[str]:
    """Return a str column as ``csv.writer`` writes each cell (quoted if it holds a delimiter, a quote or a newline)."""
    cells = values.tolist()
    written = {x: _csv_cell(x) for x in set(cells)}  # a few distinct names and files
    if all(w == x for x, w in written.items()):
        return cells
    return [written[x] for x in cells]


def _csv_cell(x: str) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([x, ""])  # a second, empty cell: a lone "" would be quoted
    return buf.getvalue()[: -len(",\n")]


def _float_cells(x: np.ndarray, *, repeats: bool = False) -> list[str]:
    """:func:`~reboundfit.report.format.short_float` of each float, ``""`` where not finite.

    ``repeats``: format each distinct value once (drop heights repeat down a campaign).  The cells are
    ``"%.15g"`` of each value, one C call per cell in place of short_float's three: a decimal of at most
    15 significant digits round-trips through a double, so the shortest ``repr`` of the rounded value has
    exactly these digits and differs only in layout, which is fixed here: an integer gains ``.0``
    (``-0`` → ``-0.0``); values of magnitude ≥ 10^14, near where ``%g`` and ``repr`` switch to an
    exponent at different places (10^15, 10^16), and below 10^-300, where subnormals hold fewer than
    15 digits, go through short_float itself.  A column of mostly zeros formats only its other values.
    """
    if repeats and x.size:
        distinct, at = np.unique(x.view(np.int64), return_inverse=True)  # bit patterns: 0.0 and -0.0 differ
        if 4 * distinct.size < x.size:
            return np.array(_float_cells(distinct.view(np.float64)), dtype=object)[at].tolist()
    zero = x == 0.0
    if 4 * np.count_nonzero(zero) > x.size:  # mostly zeros (the censoring residuals of bounces far above h_c)
        out = np.where(np.signbit(x), "-0.0", "0.0").astype(object)
        out[~zero] = _float_cells(x[~zero])
        return out.tolist()
    cells = list(map("%.15g".__mod__, x.tolist()))
    finite = np.isfinite(x)
    with np.errstate(invalid="ignore"):
        big = finite & ((np.abs(x) >= 1e14) | ((np.abs(x) < 1e-300) & (x != 0)))
        whole = finite & ~big & (np.abs(x - np.rint(x)) <= 1e-14 * np.abs(x))  # all that %.15g may print as an integer
    for j in np.flatnonzero(whole).tolist():
        c = cells[j]
        if "." not in c and "e" not in c:
            cells[j] = c + ".0"
    for j in np.flatnonzero(big).tolist():
        cells[j] = short_float(float(x[j]))
    for j in np.flatnonzero(~finite).tolist():
        cells[j] = ""
    return cells


def residuals_pointer(joint: JointFit) -> dict[str, object]:
    """Describe what ``report.json`` says in place of the residual list: the file, its row count and columns."""
    return {"file": RESIDUALS_FILE, "rows": len(joint.residuals), "columns": list(RESIDUAL_COLUMNS)}


#: Parameters reported at the top level from the joint fit.
JOINT_NAMES: tuple[str, ...] = ("alpha0", "n", "kw", "w", "beta", "psi", "resilience_percent", "restitution")


#: Version of the layout of report.json: a pipeline checks it; it grows when a key changes meaning or goes.
SCHEMA_VERSION = "1.0"


def report_dict(result: FitResult) -> dict[str, Any]:
    """Return the report object of a fit (JSON-ready, SI, no NaN)."""
    proc = result.procedure
    joint = result.joint
    out: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "name": f"rebound fit of {', '.join(Path(f).name for f in result.files)}",
        "generator": f"reboundfit {version()} (rebound fit)",
        "files": list(result.files),
        "conditions": dict(result.settings.conditions),
        "young_modulus": {"value": result.young_modulus, "unit": PARAMETERS["young_modulus"].unit},
        "poisson": {"value": result.poisson, "unit": PARAMETERS["poisson"].unit},
        "k": {"value": result.k, "unit": PARAMETERS["k"].unit},
    }
    for name in JOINT_NAMES:
        p = None if joint is None else joint.parameters.get(name)
        if p is None or finite_or_none(p.value) is None:
            # null, not {"value": null}: load_parameters then falls back to the paper's value (and says so).
            out[name] = None
            continue
        assert joint is not None  # p came from it
        out[name] = {
            "value": p.value,
            "stderr": p.stderr,
            "ci_low": p.ci_low,
            "ci_high": p.ci_high,
            "unit": PARAMETERS[name].unit,
            "source": "joint fit" if name not in TESTER_NAMES else "joint fit (from alpha0)",
            "fitted": (name if name not in TESTER_NAMES else "alpha0") in joint.fitted,
            "conditional_on": list(p.conditional_on),
        }
    for name in ("m", "v_ref"):  # the power-law alpha0(v) = alpha0 (v/v_ref)^m, only when fitted with it
        p = None if joint is None else joint.parameters.get(name)
        if joint is not None and p is not None:
            out[name] = {**p.to_dict(), "source": "joint fit", "fitted": name in joint.fitted}
    out["null_reasons"] = null_reasons(joint)
    out["adhesion"] = None if joint is None or joint.adhesion is None else joint.adhesion.to_dict()
    out["n_from_psi"] = {**proc.n_from_psi.to_dict(), "unit": "1", "source": "paper's procedure (Eq 19)"}
    out["n_from_beta"] = {**proc.n_from_beta.to_dict(), "unit": "1", "source": "paper's procedure (Eq 26)"}
    out["indenters"] = indenter_rows(result)
    out["data"] = data_summary(result.campaign)
    out["procedure"] = proc.to_dict()
    out["error_model"] = None if joint is None else dict(joint.error_model)
    out["covariance"] = covariance_entry(joint)
    out["without_outliers"] = None if joint is None else joint.without_outliers
    out["joint_fit"] = None if joint is None else _joint_dict(joint)
    out["joint_fit_error"] = result.joint_error
    out["bootstrap"] = result.bootstrap
    out["seed"] = result.seed
    if result.bulk_loss is not None or result.bulk_loss_error:
        out["bulk_loss"] = (
            result.bulk_loss.to_dict() if result.bulk_loss is not None else {"error": result.bulk_loss_error}
        )
    if result.dynamics is not None or result.dynamics_error:
        out["dynamics_fit"] = (
            result.dynamics.to_dict() if result.dynamics is not None else {"error": result.dynamics_error}
        )
    if result.sequence is not None:
        out["sequence_fit"] = {
            "errors_in_variables": result.sequence.to_dict(),
            "naive_pairs": None if result.sequence_naive is None else result.sequence_naive.to_dict(),
        }
    out["config"] = dict(result.config)
    out["provenance"] = dict(result.provenance)
    out["figures"] = dict(result.figure_files)
    out["warnings"] = all_warnings(result).to_list()
    return json_safe(out)


def null_reasons(joint: JointFit | None) -> dict[str, str]:
    """Why each joint-fit parameter that is null is null (``no_adhesion: ...``, ``at_bound: ...``, ...)."""
    if joint is None:
        return {}
    return {
        nm: p.reason
        for nm in JOINT_NAMES
        if (p := joint.parameters.get(nm)) is not None and finite_or_none(p.value) is None and p.reason
    }


def _joint_dict(joint: JointFit) -> dict[str, Any]:
    """Return the joint fit's dict, its residual list replaced by a pointer to ``residuals.csv``."""
    out = replace(joint, residuals=[]).to_dict()  # type: ignore[arg-type]  # to_dict only iterates it
    out["residuals"] = residuals_pointer(joint)
    return out


def covariance_entry(joint) -> dict[str, Any] | None:
    """Return the covariance of the fitted θ for ``predict --params`` (``kw`` enters as ln⟨k·w⟩).

    ``{"names": [...], "parametrisation": {...}, "matrix": [[...]]}`` over the parameters that were
    fitted and have a finite variance (held ones have none); None when there is none.
    """
    if joint is None or not joint.success:
        return None
    import numpy as np

    cov = np.asarray(joint.covariance, dtype=float)
    names = ("alpha0", "n", "kw")
    idx = [j for j in range(3) if names[j] in joint.fitted and np.isfinite(cov[j, j]) and cov[j, j] > 0]
    if not idx:
        return None
    sub = cov[np.ix_(idx, idx)]
    if not np.all(np.isfinite(sub)):
        return None
    return {
        "names": [names[j] for j in idx],
        "parametrisation": {"alpha0": "alpha0", "n": "n", "kw": "ln(kw)"},
        "matrix": sub.tolist(),
    }


def indenter_rows(result: FitResult) -> list[dict[str, Any]]:
    """Per indenter: size, mass, counts and critical heights (measured / procedure / fitted / free)."""
    camp = result.campaign
    joint = result.joint
    free = {} if joint is None or joint.free_hc is None else joint.free_hc.critical_heights
    pset = result.joint_parameter_set()
    rows = []
    names = indenter_order(camp.indenters)
    d = camp.drops
    code, clean = d.indenter_codes(names), d.surface == "clean"
    n_talc, n_clean, n_stuck = (
        np.bincount(code[mask], minlength=len(names)) for mask in (d.surface == "talc", clean, clean & d.stuck)
    )
    crit_rows = rows_by_name(camp.critical.indenter, names)
    for i, name in enumerate(names):
        ind = camp.indenters[name]
        hc_meas = camp.critical.critical_height[crit_rows[i]]
        j = None if joint is None else joint.indenter(name)
        fitted = None if j is None else j.critical_height_fitted_m
        fitted_reason = None if j is None else j.critical_height_fitted_reason
        if fitted is None and pset is not None and fitted_reason is None:
            fitted = indenter_critical_height(ind, pset)
        f = free.get(name)
        rows.append(
            {
                "indenter": name,
                "kind": ind.kind,
                "diameter_m": ind.diameter,
                "mass_kg": ind.mass,
                "n_talc": int(n_talc[i]),
                "n_clean": int(n_clean[i]),
                "n_stuck": int(n_stuck[i]),
                "critical_height_m": {
                    "measured": geometric_mean(hc_meas) if hc_meas.size else None,
                    "measured_all": [float(x) for x in hc_meas],
                    "procedure": result.procedure.critical_heights.get(name),
                    "bracket": (list(result.procedure.brackets[name]) if name in result.procedure.brackets else None),
                    "fitted": finite_or_none(fitted),
                    "fitted_stderr": None if j is None else finite_or_none(j.critical_height_fitted_stderr_m),
                    "fitted_reason": fitted_reason,
                    # a free h_c at its search bound is not a measurement: null (joint_fit.free_hc keeps it)
                    "free_fit": None if f is None or f.at_bound else finite_or_none(f.value),
                    "free_fit_stderr": None if f is None or f.at_bound else finite_or_none(f.stderr),
                },
                "kw_procedure": finite_or_none((result.procedure.kw_by_indenter.get(name) or (None, None, None))[2]),
                "residual_rms": None if j is None else finite_or_none(j.residual_rms),
                "peers": _peers(result, ind, pset),
            }
        )
    return rows


def _peers(result: FitResult, ind: Any, pset: Any) -> dict[str, Any]:
    """``{"thornton_ning": ...}``, with the reason beside a null one when the joint fit found no adhesion."""
    joint = result.joint
    if joint is not None and joint.adhesion is not None and joint.adhesion.absent:
        return {"thornton_ning": None, "reason": f"no_adhesion: {joint.adhesion.reason}"}
    tn = _thornton_ning_row(result, ind, pset)
    if tn is None and joint is not None and (why := joint.parameters["kw"].reason):
        return {"thornton_ning": None, "reason": why}
    return {"thornton_ning": tn}


def _thornton_ning_row(result: FitResult, ind: Any, pset: Any) -> dict[str, Any] | None:
    """Thornton & Ning's v_s and h_TN with w = ⟨k·w⟩/k of the joint fit (else the procedure's), or None."""
    kw = pset.kw if pset is not None else result.procedure.kw.value
    if kw is None or not kw > 0 or not result.k > 0:
        return None
    tn = thornton_ning(ind, young_modulus=result.young_modulus, poisson=result.poisson, w=kw / result.k)
    src = "joint fit" if pset is not None else "paper's procedure"
    return {
        "sticking_velocity_m_s": finite_or_none(tn.sticking_velocity),
        "critical_height_m": finite_or_none(tn.critical_height),
        "w_J_m2": tn.w,
        "w_source": src,
    }


def data_summary(campaign: Campaign) -> dict[str, Any]:
    """Count and ranges of the campaign (SI)."""
    d = campaign.drops
    clean = d.surface == "clean"
    out = {
        "n_drops": len(d),
        "n_talc": int((~clean).sum()),
        "n_clean": int(clean.sum()),
        "n_stuck": int((clean & d.stuck).sum()),
        "n_critical": len(campaign.critical),
        "n_indenters": len(campaign.indenters),
        "files": sorted({str(s) for s in {*d.source.tolist(), *campaign.critical.source.tolist()}}),
    }
    if len(d):
        out["drop_height_range_m"] = [float(d.drop_height.min()), float(d.drop_height.max())]
    return out


def all_warnings(result: FitResult) -> DiagnosticLog:
    """Every warning of the run, each once: reader, procedure, joint fit, report-level and figures."""
    log = DiagnosticLog()
    log.extend(w if isinstance(w, Diagnostic) else Diagnostic("input_note", str(w)) for w in result.warnings)
    log.extend(result.procedure.diagnostics())
    if result.joint_error:
        log.add("fit_failed", result.joint_error)
    joint = result.joint
    if joint is not None and not joint.success:
        log.add("fit_failed", f"joint fit did not succeed: {joint.message}")
    if joint is not None:
        log.extend(Diagnostic(w.code, f"joint fit: {w.message}") for w in joint.warnings)
    missing = [n for n in ("alpha0", "n", "kw") if result.joint_parameter(n) is None]
    if missing:
        log.add(
            "underdetermined",
            f"report.json has no joint-fit value for {', '.join(missing)}: `rebound predict --params report.json` "
            "refuses it unless the missing values are given (--n, --kw, --alpha0) or --assume-paper-adhesion",
        )
    log.extend(Diagnostic("figure_note", f"figures: {n}") for n in result.figure_notes)
    return log
