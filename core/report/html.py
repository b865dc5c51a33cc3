"""``report.html`` and ``summary.html``: one self-contained page to e-mail (formatting only).

The page holds what ``report.md`` holds, from the same numbers (:func:`~reboundfit.report.json_report.report_dict`
and the rounding of :mod:`~reboundfit.report.format`): the parameter table with units and intervals, the
joint fit's statistics and error model, the per-indenter table, the figures, every warning with its code,
the conditions of the run (``result.config``) and the provenance.

Self-contained: the figures are inlined as ``data:`` URIs of the files already written (PNG preferred,
else SVG; nothing is redrawn), the style sheet is inline, there is no script, no web font and no link
out of the page, and a Content-Security-Policy (``default-src 'none'``) makes a mail reader or browser
refuse any other load.  Responsive (tables scroll sideways on a phone, figures shrink to the width) and
printable on A4 (``@page``; figures and tables are not split across pages).  Every user-supplied text
(indenter and file names, warnings, the command) is HTML-escaped.

On the bundled sample (six PNG figures, 0.95 MB) the page is 1.28 MB, of which 15 kB is text (the
figures' base64 is the rest), and rendering it costs 9 ms (median of 5 calls of :func:`render_html`,
``time.perf_counter``; 23 ms with the report object and the write) on the shared 2-core machine where
the fit itself took 1.5 s and the figures 3.7 s.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from reboundfit.fitting.result import FitResult
from reboundfit.report.format import FIGURE_CAPTIONS, MODEL_FIGURE_CAPTIONS, fmt_g, fmt_mm, fmt_pct, format_pm
from reboundfit.report.json_report import report_dict
from reboundfit.report.tables import side_by_side
from reboundfit.units import PARAMETERS

#: File names in a report folder and in a batch folder.
REPORT_HTML = "report.html"
SUMMARY_HTML = "summary.html"

_SYMBOL = {
    "alpha0": "α<sub>0</sub>",
    "n": "n",
    "kw": "⟨k·w⟩",
    "w": "w",
    "beta": "β",
    "psi": "ψ",
    "resilience_percent": "R",
    "restitution": "e<sub>0</sub>",
}
_EMPTY: dict[str, Any] = {"value": None, "stderr": None, "ci_low": None, "ci_high": None}
_MIME = {".png": "image/png", ".svg": "image/svg+xml"}

#: The page's only style: inline, no font to fetch (the reader's sans-serif).
CSS = """
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", Arial, sans-serif;
  line-height: 1.45; color: #1a1a1a; background: #fff; margin: 0; }
main { max-width: 62rem; margin: 0 auto; padding: 1rem; }
h1 { font-size: 1.5rem; margin: 0.5rem 0; } h2 { font-size: 1.2rem; margin-top: 1.8rem;
  border-bottom: 1px solid #ddd; padding-bottom: 0.2rem; } h3 { font-size: 1.05rem; }
nav { font-size: 0.9rem; display: flex; flex-wrap: wrap; gap: 0.2rem 0.9rem; } nav a { white-space: nowrap; }
.scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; margin: 0.5rem 0; }
table { border-collapse: collapse; font-size: 0.9rem; font-variant-numeric: tabular-nums; }
th, td { border-bottom: 1px solid #e3e3e3; padding: 0.25rem 0.55rem; text-align: left; vertical-align: top; }
td.num, th.num { text-align: right; white-space: nowrap; }
thead th { border-bottom: 2px solid #999; background: #f6f6f6; }
figure { margin: 1rem 0; break-inside: avoid; page-break-inside: avoid; }
figure img { max-width: 100%; height: auto; display: block; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: #444; margin-top: 0.3rem; }
code { font-size: 0.85em; background: #f3f3f3; padding: 0 0.2em; border-radius: 3px; word-break: break-all; }
.warn li { margin-bottom: 0.3rem; } .muted { color: #666; font-size: 0.85rem; }
p, li, figcaption { overflow-wrap: anywhere; } .unit { white-space: nowrap; }
@media (max-width: 40rem) { main { padding: 0.6rem; } h1 { font-size: 1.25rem; } table { font-size: 0.8rem; } }
@page { size: A4; margin: 14mm 12mm; }
@media print {
  body { font-size: 9.5pt; } main { max-width: none; padding: 0; } nav { display: none; }
  .scroll { overflow: visible; } table { font-size: 8pt; } th, td { padding: 0.1rem 0.3rem; }
  h2 { break-after: avoid; page-break-after: avoid; } table, figure { break-inside: avoid; }
  figure img { max-height: 120mm; width: auto; border: none; } a { color: inherit; text-decoration: none; }
}
"""

#: No load of any kind but the inline style and the data: images.
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


def esc(x: Any) -> str:
    """User text shown literally in HTML (line breaks become spaces)."""
    return html.escape(" ".join(str(x).split()), quote=True)


def unit_html(unit: str) -> str:
    """Return a unit of :data:`~reboundfit.units.PARAMETERS` with its powers raised (``m^-2`` → m<sup>-2</sup>)."""
    import re

    return '<span class="unit">' + re.sub(r"\^(\S+)", r"<sup>\1</sup>", esc(unit)) + "</span>"


def page(title: str, body: Sequence[str]) -> str:
    """Return a whole self-contained HTML document around ``body`` (already HTML)."""
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{esc(title)}</title>",
            f"<style>{CSS}</style>",
            "</head>",
            "<body><main>",
            *body,
            "</main></body>",
            "</html>",
            "",
        ]
    )


def table(head: Sequence[str], rows: Sequence[Sequence[str]], numeric: Sequence[int] = ()) -> str:
    """Return a table (cells already HTML) in a sideways-scrolling box; columns ``numeric`` right-aligned."""
    num = set(numeric)

    def cell(tag: str, j: int, c: str) -> str:
        return f'<{tag} class="num">{c}</{tag}>' if j in num else f"<{tag}>{c}</{tag}>"

    h = "".join(cell("th", j, c) for j, c in enumerate(head))
    b = "".join("<tr>" + "".join(cell("td", j, c) for j, c in enumerate(r)) + "</tr>" for r in rows)
    return f'<div class="scroll"><table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table></div>'


def data_uri(path: Path) -> str | None:
    """Return the file as a ``data:`` URI (PNG or SVG), or None for another format or a missing file."""
    mime = _MIME.get(path.suffix.lower())
    if mime is None or not path.is_file():
        return None
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def figure_html(folder: Path, name: str, paths: Sequence[str], caption: str) -> str:
    """One figure, inlined from its PNG (else SVG) file in ``folder``; a note when neither was written."""
    order = sorted(paths, key=lambda p: {".png": 0, ".svg": 1}.get(Path(p).suffix.lower(), 2))
    uri = next((u for u in (data_uri(folder / p) for p in order) if u is not None), None)
    if uri is None:
        fmts = ", ".join(Path(p).suffix[1:].upper() for p in paths)
        return f'<p class="muted">{esc(name)}: written as {esc(fmts)} only (figures/), not shown here.</p>'
    return (
        f'<figure id="fig-{esc(name)}"><img src="{uri}" alt="{esc(name)}" data-figure="{esc(name)}">'
        f"<figcaption><b>{esc(name)}.</b> {esc(caption)}</figcaption></figure>"
    )


def render_html(result: FitResult, folder: str | Path, rep: Mapping[str, Any] | None = None) -> str:
    """``report.html`` of a fit whose figures are already in ``folder`` (the report folder).

    Parameters
    ----------
    result
        The fit.
    folder
        The report folder: ``result.figure_files`` are relative to it.
    rep
        Its report object (default: :func:`~reboundfit.report.json_report.report_dict`).
    """
    rep = dict(rep or report_dict(result))
    folder = Path(folder)
    body = [
        "<h1>Rebound campaign report</h1>",
        f'<p class="muted">Generated by {esc(rep["generator"])} from {esc(", ".join(result.files))}. '
        f"Rubber: E = {result.young_modulus / 1e6:.4g} MPa, ν = {result.poisson:.4g}; k = {result.k:.4g} "
        "m<sup>−n</sup> s<sup>n</sup> (w = ⟨k·w⟩/k). Values SI unless a unit says otherwise.</p>",
        '<nav><a href="#parameters">Parameters</a><a href="#joint">Joint fit</a><a href="#indenters">Indenters</a>'
        '<a href="#figures">Figures</a><a href="#warnings">Warnings</a><a href="#conditions">Conditions</a>'
        '<a href="#provenance">Provenance</a></nav>',
    ]
    body += conditions_table(rep)
    body += _parameters(result, rep)
    body += _joint(result, rep)
    body += _indenters(result, rep)
    body += _figures(result, folder)
    body += _warnings(rep)
    body += _conditions(rep)
    body += _provenance(rep)
    return page(rep.get("name") or "rebound fit", body)


def _parameters(result: FitResult, rep: Mapping[str, Any]) -> list[str]:
    joint = result.joint
    rows = []
    for name, a_est, a_note in side_by_side(result):
        b = rep[name] or _EMPTY
        lo, hi = b["ci_low"], b["ci_high"]
        ci = f"[{fmt_g(lo)}, {fmt_g(hi)}]" if lo is not None and hi is not None else "—"
        rows.append(
            [
                _SYMBOL[name],
                unit_html(PARAMETERS[name].unit),
                esc(format_pm(*a_est) + a_note),
                esc(format_pm(b["value"], b["stderr"])),
                esc(ci),
            ]
        )
    for key, label in (("n_from_psi", "n from ψ (Eq 19)"), ("n_from_beta", "n from β (Eq 26)")):
        rows.append([esc(label), "1", esc(format_pm(rep[key]["value"], rep[key]["stderr"])), "—", "—"])
    level = fmt_pct(0.95 if joint else None)
    how = f"{joint.interval_method} ({level})" if joint else "—"
    return [
        '<h2 id="parameters">Parameters: the two analyses side by side</h2>',
        "<p><b>A.</b> The paper's procedure (α<sub>0</sub> from talc; ⟨k·w⟩ from Eq 17 with n assumed = "
        f"{result.procedure.n_assumed:g}; ψ, Eq 19; β, Eq 25). <b>B.</b> The joint fit of all the data "
        f"(Eqs 17, 22); intervals: {esc(how)}. “—”: not estimated (see the warnings).</p>",
        table(
            ["quantity", "unit", "A: paper's procedure", "B: joint fit ± stderr", "B: 95 % interval"], rows, (2, 3, 4)
        ),
    ]


def _joint(result: FitResult, rep: Mapping[str, Any]) -> list[str]:
    joint = result.joint
    out = ['<h2 id="joint">Joint fit and error model</h2>']
    if joint is None:
        return [*out, f"<p>The joint fit could not run: {esc(result.joint_error or 'nothing to fit')}</p>"]
    out.append(
        f"<p>success: {esc(joint.success)}; {esc(joint.message.rstrip('.'))}. Fitted: "
        f"{esc(', '.join(joint.fitted) or 'nothing')}. χ²<sub>red</sub> = {fmt_g(joint.chi2_red)} "
        f"(χ² = {fmt_g(joint.chi2)}, {joint.ndata} data, {joint.nvarys} free parameters); "
        f"AIC = {fmt_g(joint.aic)}, BIC = {fmt_g(joint.bic)}.</p>"
    )
    em = dict(joint.error_model or {})
    if "sigma_abs_m" in em:
        crit = em.get("critical_rel") or {}

        def sig(e: Mapping[str, Any], scale: float) -> tuple[str, str]:
            v = fmt_g(None if e.get("value") is None else e["value"] * scale, 3)
            se = "—" if e.get("stderr") is None else fmt_g(e["stderr"] * scale, 2)
            return v, se

        a, r = sig(em["sigma_abs_m"], 1e3), sig(em["sigma_rel"], 100)
        kind = "estimated by maximum likelihood with the physics" if em.get("kind") == "estimated" else "fixed"
        rows = [
            ["σ<sub>abs</sub> of h′", "mm", a[0], a[1], "fitted" if em["sigma_abs_m"].get("fitted") else "held"],
            ["σ<sub>rel</sub> of h′", "%", r[0], r[1], "fitted" if em["sigma_rel"].get("fitted") else "held"],
            [
                "σ of ln h<sub>c</sub> (measured)",
                "%",
                fmt_g(100 * (crit.get("value") or 0), 3),
                "—",
                f"from repeats ({crit.get('dof')} dof)" if crit.get("from_repeats") else "assumed (no repeats)",
            ],
            ["stuck/bounce smearing in ln h", "%", fmt_g(100 * (em.get("censor_rel") or 0), 3), "—", "assumed"],
        ]
        ke = em.get("known_errors")
        if ke:  # σ² = σ_model² + sd²: the known reading errors of the rebound_height_sd column
            med = fmt_g(None if ke.get("median_m") is None else ke["median_m"] * 1e3, 3)
            how = f"known, column {esc(ke['column'])}, {esc(ke['rows'])} rows (median); σ² = σ_model² + sd²"
            rows.append(["sd of h′ (known reading error)", "mm", med, "—", how])
        out += [
            f"<h3>Error model ({esc(kind)})</h3>",
            "<p>σ(h′)² = σ<sub>abs</sub>² + (σ<sub>rel</sub>·h′)², talc and clean rebounds alike "
            f"({esc(em.get('n_rebounds'))} rebound heights). Every stderr and interval depends on it.</p>",
            table(["σ", "unit", "value", "stderr", "how"], rows, (2, 3)),
        ]
    corr = joint.correlation
    if corr and corr.names:
        rows = [[esc(n), *(fmt_g(x, 3) for x in r)] for n, r in zip(corr.names, corr.matrix, strict=False)]
        out += ["<h3>Correlation matrix</h3>", table(["", *map(esc, corr.names)], rows, range(1, len(corr.names) + 1))]
    if joint.free_hc:
        f = joint.free_hc
        out.append(
            f"<p><b>One ⟨k·w⟩ for every indenter?</b> Free h<sub>c</sub> per indenter: ΔAIC = {fmt_g(f.delta_aic)}, "
            f"ΔBIC = {fmt_g(f.delta_bic)} (free minus shared). {esc(f.verdict)}</p>"
        )
    bl, dyn = result.bulk_loss, result.dynamics
    if bl is not None:
        v = bl.viscoelastic
        out.append(
            f"<p><b>Bulk loss (--bulk-loss viscoelastic):</b> A = {esc(format_pm(v.value, v.stderr, 1e6))} µs "
            f"against the constant α<sub>0</sub> = {esc(format_pm(bl.constant.value, bl.constant.stderr))}: "
            f"ΔAIC = {fmt_g(bl.delta_aic)}, ΔBIC = {fmt_g(bl.delta_bic)}. {esc(bl.verdict)} (report.md has the "
            "full comparison).</p>"
        )
    elif result.bulk_loss_error:
        out.append(f"<p><b>Bulk loss:</b> not fitted: {esc(result.bulk_loss_error)}</p>")
    if dyn is not None:
        vals = ", ".join(
            f"{_SYMBOL[n]} = {esc(format_pm(dyn.values[n], dyn.stderr[n]))}" for n in ("alpha0", "n", "kw")
        )
        out.append(
            f"<p><b>Dynamics (--model dynamics):</b> {vals}; AIC = {fmt_g(dyn.aic)} against the closed form's "
            f"{fmt_g(dyn.closed_form_aic)} (report.md has the full comparison).</p>"
        )
    elif result.dynamics_error:
        out.append(f"<p><b>Dynamics fit:</b> not fitted: {esc(result.dynamics_error)}</p>")
    return out


def _indenters(result: FitResult, rep: Mapping[str, Any]) -> list[str]:
    rows = []
    for row in rep["indenters"]:
        hc = row["critical_height_m"]
        meas = hc["measured_all"]
        tn = (row.get("peers") or {}).get("thornton_ning") or {}
        rows.append(
            [
                esc(row["indenter"]),
                esc(row["kind"]),
                f"{row['diameter_m'] * 1e3:.4g}",
                f"{row['mass_kg'] * 1e3:.4g}",
                str(row["n_talc"]),
                str(row["n_clean"]),
                str(row["n_stuck"]),
                fmt_mm(hc["measured"]) + (f" (×{len(meas)})" if len(meas) > 1 else ""),
                fmt_mm(hc["procedure"]),
                fmt_mm(hc["fitted"], hc["fitted_stderr"]),
                fmt_mm(hc["free_fit"], hc["free_fit_stderr"]),
                fmt_g(row["kw_procedure"]),
                fmt_g(row["residual_rms"], 3),
                fmt_g(None if tn.get("critical_height_m") is None else tn["critical_height_m"] * 1e6),
            ]
        )
    head = [
        "indenter",
        "kind",
        "D [mm]",
        "M [g]",
        "talc",
        "clean",
        "stuck",
        "h<sub>c</sub> measured [mm]",
        "procedure [mm]",
        "shared model [mm]",
        "free h<sub>c</sub> [mm]",
        "⟨k·w⟩ from Eq 17",
        "residual rms",
        "h<sub>TN</sub> [µm]",
    ]
    return [
        '<h2 id="indenters">Indenters and critical heights</h2>',
        "<p>Drop counts per surface; h<sub>c</sub> measured (geometric mean of repeats), from the procedure "
        "(Eq 17), from the joint fit's shared model (± stderr) and from the free-h<sub>c</sub> variant; ⟨k·w⟩ "
        "from Eq 17 per indenter (the procedure); h<sub>TN</sub>: Thornton &amp; Ning's elastic-adhesive "
        "sticking height with w = ⟨k·w⟩/k (no crack-speed enhancement, hence far below Eq 17).</p>",
        table(head, rows, range(2, 14)),
    ]


def _figures(result: FitResult, folder: Path) -> list[str]:
    out = ['<h2 id="figures">Figures</h2>']
    if not result.figure_files:
        return [*out, '<p class="muted">No figures were drawn (--no-plots).</p>']
    captions = {**FIGURE_CAPTIONS, **MODEL_FIGURE_CAPTIONS}
    for name, paths in result.figure_files.items():
        out.append(figure_html(folder, name, paths, captions.get(name, name)))
    return out


def _warnings(rep: Mapping[str, Any]) -> list[str]:
    items = [f"<li><code>{esc(w['code'])}</code> {esc(w['message'])}</li>" for w in rep["warnings"]]
    return ['<h2 id="warnings">Warnings and notes</h2>', f'<ul class="warn">{"".join(items) or "<li>none</li>"}</ul>']


def _flat(config: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in config.items():
        if isinstance(v, Mapping):
            out += _flat(v, f"{prefix}{k}.") or [(f"{prefix}{k}", "(none)")]
        else:
            out.append((f"{prefix}{k}", v))
    return out


def conditions_table(rep: Mapping[str, Any]) -> list[str]:
    """Return the test conditions (``[conditions]``, ``--condition``) as a small table; nothing when none were given."""
    cond = rep.get("conditions") or {}
    if not cond:
        return []
    rows = [[f"<code>{esc(k)}</code>", esc(v)] for k, v in cond.items()]
    return ['<h2 id="test-conditions">Test conditions</h2>', table(["condition", "value"], rows)]


def _conditions(rep: Mapping[str, Any]) -> list[str]:
    cfg = rep.get("config") or {}
    out = ['<h2 id="conditions">Conditions of the run</h2>']
    if not cfg:
        return [*out, '<p class="muted">No settings recorded.</p>']
    rows = [[f"<code>{esc(k)}</code>", esc(v)] for k, v in _flat(cfg)]
    intro = "<p>The settings, in the grammar of a fit file (<code>fit.toml</code>, SI).</p>"
    return [*out, intro, table(["setting", "value"], rows)]


def _provenance(rep: Mapping[str, Any]) -> list[str]:
    prov = rep.get("provenance") or {}
    out = ['<h2 id="provenance">Provenance</h2>']
    if not prov:
        return [*out, '<p class="muted">Not recorded.</p>']
    vers = ", ".join(f"{esc(k)} {esc(v)}" for k, v in (prov.get("versions") or {}).items() if v)
    out += [
        "<ul>",
        f"<li>created {esc(prov.get('created_utc'))} (UTC) by "
        f"<code>{esc(' '.join(prov.get('command') or []))}</code></li>",
        f"<li>versions: {vers}</li>",
    ]
    out += [
        f"<li>input <code>{esc(i['path'])}</code>: {esc(i['rows'])} rows, sha256 <code>{esc(i['sha256'])}</code></li>"
        for i in prov.get("inputs") or []
    ]
    return [*out, "</ul>"]


def render_summary_html(rows: Sequence[Mapping[str, Any]], figure: Path | None = None) -> str:
    """``summary.html`` of a batch: the per-sample table and the comparison figure (inlined from ``figure``)."""
    failed = [r for r in rows if r["error"]]
    body = [
        "<h1>Rebound batch summary</h1>",
        f"<p>{len(rows)} samples, {len(rows) - len(failed)} fitted"
        + (f", {len(failed)} failed (see below)" if failed else "")
        + ". Values: the joint fit of each sample (SI); each sample's full report is in its folder "
        "(report.html).</p>",
    ]
    trs = []
    for r in rows:
        if r["error"]:
            trs.append([esc(r["sample"]), "failed", "", "", "", "", "", "", "", ""])
            continue
        trs.append(
            [
                esc(r["sample"]),
                esc(format_pm(r["alpha0"], r["alpha0_stderr"])),
                esc(format_pm(r["n"], r["n_stderr"])),
                esc(format_pm(r["kw"], r["kw_stderr"])),
                esc(format_pm(r["w"], r["w_stderr"])),
                esc(format_pm(r.get("resilience_percent"), r.get("resilience_percent_stderr"))),
                esc(format_pm(r.get("restitution"), r.get("restitution_stderr"))),
                fmt_g(r["beta"]),
                fmt_g(r["psi"]),
                str(r["warnings"]),
            ]
        )
    head = ["sample", "α<sub>0</sub>", "n", "⟨k·w⟩ [J m<sup>−(2+n)</sup> s<sup>n</sup>]", "w [J m<sup>−2</sup>]"]
    body.append(table([*head, "R [%]", "e<sub>0</sub>", "β", "ψ", "warnings"], trs, range(1, 10)))
    if failed:
        items = "".join(f"<li><b>{esc(r['sample'])}</b>: {esc(r['error'])}</li>" for r in failed)
        body += ["<h2>Failed samples</h2>", f'<ul class="warn">{items}</ul>']
    if figure is not None:
        body += [
            "<h2>Comparison</h2>",
            figure_html(
                figure.parent,
                "comparison",
                [figure.name],
                "α0, n and ⟨k·w⟩ of the joint fit per sample, with ±1 standard error bars.",
            ),
        ]
    return page("rebound batch summary", body)
