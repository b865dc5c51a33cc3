"""The summary that ``rebound fit`` prints on the terminal."""

from __future__ import annotations

import html
from typing import Any

from reboundfit.fitting.result import FitResult
from reboundfit.report import json_report, tables
from reboundfit.report.format import EMPTY_PARAMETER, PARAMETER_SYMBOLS, null_tag
from reboundfit.report.format import fmt_g as _g
from reboundfit.report.format import fmt_mm as _mm
from reboundfit.report.format import format_pm as _pm
from reboundfit.report.json_report import report_dict
from reboundfit.report.tables import side_by_side
from reboundfit.units import PARAMETERS

_EMPTY = EMPTY_PARAMETER
_SYMBOL = PARAMETER_SYMBOLS


def format_summary(result: FitResult) -> str:
    """Summary table printed by ``rebound fit``."""
    rep = report_dict(result)
    data = rep["data"]
    L = [
        f"read {data['n_drops']} drops ({data['n_talc']} talc, {data['n_clean']} clean, {data['n_stuck']} stuck), "
        f"{data['n_critical']} critical heights, {data['n_indenters']} indenters",
        "",
        f"{'':14}{'unit':>16}  {'A: paper procedure':>24}  {'B: joint fit':>24}",
    ]
    for name, a_est, _note in side_by_side(result):
        b = rep[name] or _EMPTY
        a = _pm(*a_est) + (" (assumed)" if name == "n" else "")
        bt = _pm(b["value"], b["stderr"]) if b["value"] is not None else null_tag(rep["null_reasons"].get(name))
        L.append(f"{_SYMBOL[name]:14}{PARAMETERS[name].unit:>16}  {a:>24}  {bt:>24}")
    L.append(f"{'n from ψ':14}{'1':>16}  {_pm(rep['n_from_psi']['value'], rep['n_from_psi']['stderr']):>24}")
    L.append(f"{'n from β':14}{'1':>16}  {_pm(rep['n_from_beta']['value'], rep['n_from_beta']['stderr']):>24}")
    joint = result.joint
    if joint:
        L.append(
            f"joint fit: {'converged' if joint.success else 'NOT converged'}, χ²_red = "
            f"{_g(joint.chi2_red)}, intervals: {joint.interval_method}"
        )
        adh = rep.get("adhesion")
        if adh:
            L.append(f"adhesion: {adhesion_text(adh)}")
        free = joint.free_hc
        if free:
            L.append(
                f"free h_c per indenter: ΔAIC = {_g(free.delta_aic)}, ΔBIC = {_g(free.delta_bic)} — {free.verdict}"
            )
    L += _model_lines(result)
    L += [
        "",
        f"{'indenter':<12} {'D [mm]':>7} {'M [g]':>7} {'h_c measured':>13} {'procedure':>10} "
        f"{'shared fit':>16} {'free h_c':>16}   [mm]",
    ]
    for row in rep["indenters"]:
        hc = row["critical_height_m"]
        L.append(
            f"{row['indenter']:<12} {row['diameter_m'] * 1e3:7.4g} {row['mass_kg'] * 1e3:7.4g} "
            f"{_mm(hc['measured']):>13} {_mm(hc['procedure']):>10} {_fitted_hc(hc):>16} "
            f"{_mm(hc['free_fit'], hc['free_fit_stderr']):>16}"
        )
    n_w = len(rep["warnings"])
    if n_w:
        L += ["", f"{n_w} warning(s)/note(s):"] + [f"  - [{w['code']}] {w['message']}" for w in rep["warnings"]]
    return "\n".join(L)


def adhesion_text(adh: dict[str, Any]) -> str:
    """Return the adhesion verdict in one line: ``no adhesion (LR ..., p ...): ...``."""
    head = {"adhesion": "yes", "no_adhesion": "NO", "not_tested": "not tested"}.get(adh["verdict"], adh["verdict"])
    return f"{head} — {adh['reason']}"


def _fitted_hc(hc: dict[str, Any]) -> str:
    """Return the shared-model h_c [mm] ± stderr, or ``— (reason)``."""
    if hc["fitted"] is None:
        return null_tag(hc.get("fitted_reason"))
    return _mm(hc["fitted"], hc["fitted_stderr"])


def _model_lines(result: FitResult) -> list[str]:
    """One or two lines per opt-in model (``--bulk-loss viscoelastic``, ``--model dynamics``)."""
    L: list[str] = []
    bl, dyn = result.bulk_loss, result.dynamics
    for label, fit in (("sequence fit (errors in variables)", result.sequence), ("naive pairs", result.sequence_naive)):
        if fit is not None:
            ps = fit.parameters
            vals = ", ".join(
                f"{_SYMBOL[n]} = {_pm(ps[n].value, ps[n].stderr)}" if ps[n].value is not None else f"{_SYMBOL[n]} null"
                for n in ("alpha0", "n", "kw")
            )
            L.append(f"{label}: {vals}")
    if bl is not None:
        v = bl.viscoelastic
        L.append(
            f"bulk loss: viscoelastic A = {_pm(v.value, v.stderr, 1e6)} µs vs constant α0 = "
            f"{_pm(bl.constant.value, bl.constant.stderr)}: ΔAIC = {_g(bl.delta_aic)} — {bl.verdict}"
        )
    elif result.bulk_loss_error:
        L.append(f"bulk loss: not fitted ({result.bulk_loss_error})")
    if dyn is not None:
        vals = ", ".join(f"{_SYMBOL[n]} = {_pm(dyn.values[n], dyn.stderr[n])}" for n in ("alpha0", "n", "kw"))
        L.append(
            f"dynamics fit: {vals}; AIC {_g(dyn.aic)} vs closed form {_g(dyn.closed_form_aic)} "
            f"({dyn.evaluations} evaluations, {dyn.seconds:.3g} s)"
        )
    elif result.dynamics_error:
        L.append(f"dynamics fit: not fitted ({result.dynamics_error})")
    return L


# --- notebook display ------------------------------------------------------------------------------------

#: Longest plain repr of a fit (the warnings are cut to fit).
REPR_LIMIT = 2000


def _statistics(result: FitResult) -> list[tuple[str, str]]:
    joint = result.joint
    if joint is None:
        return []
    return [
        ("data points", str(joint.ndata)),
        ("variables", str(joint.nvarys)),
        ("χ²", _g(joint.chi2)),
        ("χ²_red (Gaussian blocks)", _g(joint.chi2_red)),
        ("AIC", _g(joint.aic)),
        ("BIC", _g(joint.bic)),
    ]


def _correlations(result: FitResult, least: float = 0.1) -> list[tuple[str, str, float]]:
    joint = result.joint
    if joint is None or joint.correlation is None:
        return []
    c = joint.correlation
    pairs = [(a, b, c.matrix[i][j]) for i, a in enumerate(c.names) for j, b in enumerate(c.names) if j > i]
    return sorted((p for p in pairs if abs(p[2]) >= least), key=lambda p: -abs(p[2]))


def fit_repr(result: FitResult) -> str:
    """Return the plain repr of a :class:`~reboundfit.fitting.result.FitResult`.

    Method, statistics, parameters, correlations and warnings, at most :data:`REPR_LIMIT` characters.
    """
    rep = report_dict(result)
    names = ", ".join(rep["files"]) if rep["files"] else "a campaign"
    L = [f"<FitResult: rebound fit of {names}>", f"  method: {result.method}"]
    stats = _statistics(result)
    if stats:
        L.append("  " + ", ".join(f"{k} {v}" for k, v in stats))
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        b = rep.get(name)
        value = "null" if not b else _pm(b["value"], b["stderr"])
        L.append(f"  {_SYMBOL[name]:6} = {value} [{PARAMETERS[name].unit}]")
    corr = _correlations(result)
    if corr:
        L.append("  correlations: " + ", ".join(f"({_SYMBOL[a]}, {_SYMBOL[b]}) {r:+.3f}" for a, b, r in corr))
    warns = [f"{w['code']}: {w['message']}" for w in rep["warnings"]]
    head = "\n".join(L)
    if warns:
        head += f"\n  warnings ({len(warns)}):"
        for i, w in enumerate(warns):
            line = "\n    " + (w if len(w) <= 110 else w[:107] + "...")
            more = f"\n    ... and {len(warns) - i} more (result.to_dict()['warnings'])"
            if len(head) + len(line) + len(more) > REPR_LIMIT:
                head += more
                break
            head += line
    return head[:REPR_LIMIT]


def simulation_lines(run: Any) -> list[str]:
    """Lines of the plain repr of a simulation run (:class:`~reboundfit.api.SimulationRun`)."""
    r = run.result
    d = r.drops
    n = len(d.drop_height)
    stuck = int(d.stuck.sum()) if n else 0
    names = sorted({str(x) for x in d.indenter})
    L = [
        f"<SimulationRun: {n} drops ({stuck} stuck) of {len(names)} indenters: {', '.join(names[:6])}"
        + (", ..." if len(names) > 6 else "")
        + ">",
        f"  critical heights: {0 if r.critical is None else len(r.critical.indenter)} (.critical)",
        "  tables: .drops (measured heights as drop_height_m, rebound_height_m; true_* noise-free), .to_dict()",
    ]
    return L


def fit_html(result: FitResult) -> str:
    """HTML for a notebook.

    In the manner of lmfit's ``_repr_html_``: the method and fit statistics, the parameters with their errors and
    intervals, the correlations and the warnings (names escaped).
    """
    esc = html.escape
    parts = [
        f"<h4>rebound fit of {esc(', '.join(result.files) or 'a campaign')}</h4>",
        f"<p><b>method:</b> {esc(result.method)}</p>",
    ]
    stats = _statistics(result)
    if stats:
        rows = "".join(f"<tr><td>{esc(k)}</td><td>{esc(v)}</td></tr>" for k, v in stats)
        parts.append(f"<table><caption>fit statistics</caption>{rows}</table>")
    parts.append(tables.parameters_frame(result).to_html(na_rep="—", float_format=lambda x: f"{x:.4g}", escape=True))
    corr = _correlations(result)
    if corr:
        rows = "".join(
            f"<tr><td>{esc(_SYMBOL[a])}</td><td>{esc(_SYMBOL[b])}</td><td>{r:+.4f}</td></tr>" for a, b, r in corr
        )
        parts.append(f"<table><caption>correlations (|r| ≥ 0.1)</caption>{rows}</table>")
    warns = "".join(f"<li><code>{esc(d.code)}</code> {esc(d.message)}</li>" for d in json_report.all_warnings(result))
    if warns:
        parts.append(f"<p><b>warnings</b></p><ul>{warns}</ul>")
    return "".join(parts)
