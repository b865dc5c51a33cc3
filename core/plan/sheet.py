"""The terminal summary of a plan (``rebound plan`` without ``--json``).

The measurement sheet of a plan: ``plan.csv``, ``plan.md``, ``plan.png`` and the JSON form.

``plan.csv`` has exactly the columns of a ``drops.csv`` that ``rebound fit`` reads
(``indenter, diameter_mm, mass_g, surface, drop_height_mm, rebound_height_mm``) with the
rebound column left empty; the lab writes the rebound heights in it (0 for a ball that
stuck) and passes the file to ``rebound fit`` as it is.  Units only here, at the edge.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from reboundfit.plan import information as L
from reboundfit.plan.design import NAIVE_TALC_SHARE, SHIFT, Design, Plan, PlanRequest, SeriesPlan
from reboundfit.plan.information import covariance, md_text

#: Columns of plan.csv: those of drops.csv.
COLUMNS: tuple[str, ...] = ("indenter", "diameter_mm", "mass_g", "surface", "drop_height_mm", "rebound_height_mm")
#: File names written by :func:`write_sheet`.
CSV_NAME, MD_NAME, FIGURE_NAME, JSON_NAME = "plan.csv", "plan.md", "plan.png", "plan.json"


def _mm(x: float) -> float:
    return float(f"{x * 1e3:.6g}")


def _g(x: float) -> float:
    return float(f"{x * 1e3:.6g}")


def drop_rows(request: PlanRequest, design: Design) -> list[dict[str, Any]]:
    """One dict per planned drop: indenter, diameter_mm, mass_g, surface, drop_height_mm."""
    rows = []
    for j, s, h in zip(design.which, design.surface, design.height, strict=True):
        ind = request.indenters[int(j)]
        rows.append(
            {
                "indenter": ind.name,
                "diameter_mm": _mm(ind.diameter),
                "mass_g": _g(ind.mass),
                "surface": str(s),
                "drop_height_mm": _mm(float(h)),
            }
        )
    return rows


def config_dict(plan: Plan, seed: int | None = None, check: int | None = None) -> dict[str, Any]:
    """Return the effective inputs of a plan (units named in the keys)."""
    r = plan.request
    p = r.params
    return {
        "young_modulus": p.young_modulus,
        "poisson": p.poisson,
        "k": p.k,
        "guess": {"alpha0": p.alpha0, "n": p.n, "kw": p.kw}
        | ({} if r.alpha0_rate is None else {"m": r.alpha0_rate[0], "v_ref_m_s": r.alpha0_rate[1]}),
        "indenters": [{"name": i.name, "diameter_mm": _mm(i.diameter), "mass_g": _g(i.mass)} for i in r.indenters],
        "drops": int(r.drops),
        "min_height_mm": _mm(r.min_height),
        "max_height_mm": _mm(r.max_height),
        "sigma_rel": r.errors.rebound_rel,
        "sigma_abs_mm": _mm(r.errors.rebound_abs),
        "censor_rel": r.errors.censor_scale,
        "optimise": r.criterion.to_text(),
        "criterion": r.criterion.describe(),
        "robust": bool(r.robust),
        "grid_points": int(r.grid_points),
        "target": plan.target,
        "seed": seed,
        "check": check,
    }


def plan_dict(plan: Plan, seed: int | None = None, check: int | None = None) -> dict[str, Any]:
    """Return the ``--json`` object: drops, predicted and naive stderr, config, sensitivity, check."""
    di = plan.design.information(plan.request)
    return {
        "drops": drop_rows(plan.request, plan.design),
        "predicted_stderr": dict(plan.predicted),
        "naive_stderr": dict(plan.naive_stderr),
        "config": config_dict(plan, seed, check),
        "summary": {
            "clean": int(np.sum(plan.design.surface == "clean")),
            "talc": int(np.sum(plan.design.surface == "talc")),
            "expected_stuck": float(di.p_stick.sum()),
            "naive_drops": drop_rows(plan.request, plan.naive),
        },
        "sensitivity": plan.sensitivity,
        "check": plan.check,
    }


def write_csv(plan: Plan, path: str | Path) -> None:
    """Write ``plan.csv`` (the columns of drops.csv, rebound heights empty)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(COLUMNS)
        for row in drop_rows(plan.request, plan.design):
            w.writerow([row["indenter"], f"{row['diameter_mm']:g}", f"{row['mass_g']:g}", row["surface"],
                        f"{row['drop_height_mm']:g}", ""])  # fmt: skip


def _literal(text: str) -> str:
    """Return a user's name drawn as written: matplotlib would read ``$...$`` as TeX."""
    return str(text).replace("\\", "\\\\").replace("$", r"\$")


#: Markers and line styles of the indenters by index (never colour alone; as the fit figures do).
_MARKERS = "osD^v<>phP*"
_LINESTYLES: tuple[Any, ...] = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 2)))


def figure(plan: Plan) -> Any:
    """Make the planned heights on the predicted h'(h)/h curves (Eq 22) at the guess (a ``matplotlib.figure.Figure``).

    Drawn in the active style (``rebound plan --style``; the user's rcParams in the library); each
    indenter has the active cycle's colour, its own marker and its own line style.
    """
    import matplotlib
    from matplotlib.figure import Figure

    r = plan.request
    p = r.params
    managed = bool(matplotlib.rcParams["figure.constrained_layout.use"])
    width = float(matplotlib.rcParams["figure.figsize"][0]) if managed else 6.4
    fig = Figure(figsize=(width, width * 0.72))
    ax = fig.add_subplot()
    grid = np.geomspace(r.min_height, r.max_height, 400)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key().get("color") or ["k"]
    d = plan.design
    info = d.information(r)
    for j, ind in enumerate(r.indenters):
        c, mk, ls = colours[j % len(colours)], _MARKERS[j % len(_MARKERS)], _LINESTYLES[j % len(_LINESTYLES)]
        hc, hp = L.model_curve(ind, p, grid, r.rate())
        ratio = hp / grid
        label = f"{_literal(ind.name)} ($h_c$ ≈ {hc * 1e3:.3g} mm)"
        ax.plot(grid * 1e3, ratio, color=c, ls=ls, lw=1.2, marker=mk, markevery=[], label=label)
        if r.min_height <= hc <= r.max_height:
            ax.axvline(hc * 1e3, color=c, ls=":", lw=0.8)
        rows = np.flatnonzero((d.which == j) & (d.surface == "clean"))
        if len(rows):
            hs, counts = np.unique(d.height[rows], return_counts=True)
            model = np.array([info.rebound[rows][d.height[rows] == h][0] for h in hs])
            ax.scatter(hs * 1e3, model / hs, s=14 + 10 * counts, color=c, marker=mk, edgecolor="k", lw=0.5, zorder=3)
            repeated = [(h, m, n) for h, m, n in zip(hs, model, counts, strict=True) if n > 1]
            for k, (h, m, n) in enumerate(repeated):  # left of one, right of the next: neighbours stay apart
                dx, ha = ((-4, "right") if k % 2 == 0 else (4, "left")) if len(repeated) > 1 else (4, "left")
                ax.annotate(f"×{n}", (h * 1e3, m / h), xytext=(dx, 4), textcoords="offset points", ha=ha,
                            fontsize="x-small")  # fmt: skip
    talc = d.surface == "talc"
    ax.axhline(p.alpha0, color="0.3", ls="--", lw=0.8, label=rf"talc: $h'/h = \alpha_0$ = {p.alpha0:.3g}")
    if talc.any():
        hs, counts = np.unique(d.height[talc], return_counts=True)
        ax.scatter(hs * 1e3, np.full(len(hs), p.alpha0), marker="s", s=14 + 10 * counts, color="0.3", zorder=3,
                   label="talc drops")  # fmt: skip
        for h, n in zip(hs, counts, strict=True):
            if n > 1:
                ax.annotate(
                    f"×{n}", (h * 1e3, p.alpha0), xytext=(4, -9), textcoords="offset points", fontsize="x-small"
                )
    ax.set_xscale("log")
    _plain_log_ticks(ax.xaxis)
    ax.set_xlim(r.min_height * 1e3 / 1.1, r.max_height * 1e3 * 1.1)
    ax.set_ylim(-0.02, 1.08 * p.alpha0 + 0.02)
    ax.set_xlabel("drop height $h$ [mm]")
    ax.set_ylabel("predicted $h'/h$")
    ax.set_title(f"Planned drops ({len(d)}; marker area ∝ repeats) on the guessed rubber", fontsize="medium")
    # Below the axes: inside, the curves and the α0 line leave no corner free.
    if managed:  # the layout makes the room
        fig.legend(fontsize="small", loc="outside lower left")
    else:
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(0.0, -0.16), borderaxespad=0.0)
    if not managed:
        fig.set_size_inches(6.4, 4.2 + 0.18 * (len(r.indenters) + 2))
        fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.13 + 0.38 * (len(r.indenters) + 2) / 9)
    return fig


def _plain_log_ticks(axis: Any) -> None:
    """Put plain-number labels at 1, 2, 5 × 10^k on a log axis (as the fit figures have)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0), numticks=15))
    axis.set_major_formatter(FuncFormatter(lambda x, _p: f"{x:g}"))
    axis.set_minor_formatter(NullFormatter())


def save_figure(plan: Plan, path: str | Path) -> None:
    """Write the figure as PNG (no pyplot, no global matplotlib state)."""
    fig = figure(plan)
    fig.savefig(path, bbox_inches="tight", metadata={"Software": None})


def _fmt(x: float | None, digits: int = 3) -> str:
    return "not determined" if x is None else f"{x:.{digits}g}"


def _gain(naive: float | None, plan: float | None) -> str:
    if naive is None or plan is None:
        return "—"
    return f"{naive / plan:.2g}×"


def _group_effects(plan: Plan) -> list[tuple[str, int, str]]:
    """For each group of drops (an indenter on clean, all talc drops): σ(n) without that group."""
    r, d = plan.request, plan.design
    info = d.information(r).info
    out = []
    groups = [(f"{ind.name} clean", (d.which == j) & (d.surface == "clean")) for j, ind in enumerate(r.indenters)]
    groups.append(("talc", d.surface == "talc"))
    for label, mask in groups:
        if not mask.any():
            continue
        cov = covariance(info[~mask].sum(axis=0))
        shown = "not determined" if cov is None else f"{math.sqrt(cov[1, 1]):.3g}"
        out.append((label, int(mask.sum()), shown))
    return out


def markdown(plan: Plan, seed: int | None = None) -> str:
    """Return the text of ``plan.md``: inputs, the drops, why, predicted errors, sensitivity, check, assumptions."""
    di = plan.design.information(plan.request)
    sections = (
        _inputs_section(plan, di),
        _drops_section(plan, di),
        _why_section(plan),
        _errors_section(plan),
        _sensitivity_section(plan),
        _check_section(plan),
        _assumptions_section(seed),
    )
    return "\n".join(line for section in sections for line in section)


def _inputs_section(plan: Plan, di: Any) -> list[str]:
    r, d, p = plan.request, plan.design, plan.request.params
    lines = [
        "# Campaign plan",
        "",
        f"{len(d)} drops: {int(np.sum(d.surface == 'clean'))} on the clean surface, "
        f"{int(np.sum(d.surface == 'talc'))} on talc, heights {r.min_height * 1e3:g}–{r.max_height * 1e3:g} mm. "
        f"Expected stuck drops: {di.p_stick.sum():.1f}. The measurement sheet is `{CSV_NAME}`: write each rebound "
        "height in `rebound_height_mm` (0 when the ball sticks) and run `rebound fit plan.csv` with the same "
        "`--young-modulus`, `--poisson` and `--k`.",
        "",
        "## Inputs",
        "",
        f"- Guessed rubber: E = {p.young_modulus / 1e6:.4g} MPa, ν = {p.poisson:.3g}, k = {p.k:.4g} m^-n s^n, "
        f"α0 = {p.alpha0:.4g}, n = {p.n:.4g}, ⟨k·w⟩ = {p.kw:.4g} J m^-(2+n) s^n.",
        f"- Noise the fit will assume: σ(h') = √(({r.errors.rebound_abs * 1e3:g} mm)² + "
        f"({r.errors.rebound_rel:g}·h')²) on every rebound; stuck/bounce modelled as the fit does, a probit "
        f"in ln(h/h_c) of scale {r.errors.censor_scale:g}.",
        f"- Criterion: {r.criterion.describe()}"
        + (
            f", averaged (in logs) over the guess and the guess with n or ⟨k·w⟩ moved by ±{SHIFT:.0%} "
            "(robust to a wrong guess)."
            if r.robust
            else ", at the guess only (not hedged against a wrong guess)."
        ),
    ]
    if plan.target:
        wanted = ", ".join(
            f"{nm} ≤ {t['value'] * 100:g} %" if t["relative"] else f"{nm} ≤ {t['value']:g}"
            for nm, t in plan.target.items()
        )
        lines.append(f"- Target: {wanted}; {len(d)} drops is the smallest budget whose optimal design reaches it.")
    return lines


def _drops_section(plan: Plan, di: Any) -> list[str]:
    r, d = plan.request, plan.design
    lines = ["", "## The drops", "", "| indenter | surface | h [mm] | repeats | h/h_c | P(stick) | h' [mm] |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    seen: set[tuple[int, str, float]] = set()
    for i, (j, s, h) in enumerate(zip(d.which, d.surface, d.height, strict=True)):
        key = (int(j), str(s), float(h))
        if key in seen:
            continue
        seen.add(key)
        count = int(np.sum((d.which == j) & (d.surface == s) & (d.height == h)))
        hc = di.critical_height[i]
        lines.append(
            f"| {md_text(r.indenters[int(j)].name)} | {s} | {h * 1e3:g} | {count} | "
            f"{'—' if s == 'talc' else f'{h / hc:.3g}'} | {'—' if s == 'talc' else f'{di.p_stick[i]:.2f}'} | "
            f"{di.rebound[i] * 1e3:.3g} |"
        )
    return lines


def _why_section(plan: Plan) -> list[str]:
    lines = [
        "",
        "## Why these heights",
        "",
        "Each drop's expected Fisher information about (α0, n, ln⟨k·w⟩) was computed from the joint fit's own "
        "likelihood at the guess, and the budget was allocated over every indenter at log-spaced heights between "
        "the limits, on clean and on talc, to minimise the criterion (a greedy design refined by Fedorov "
        "exchanges). What the information says:",
        "",
        "- n is read from how h_c changes from one indenter to another (Eq 17, exponent 10/(6−3n)) and from the "
        "curvature of h'(h) just above h_c (Eq 22, exponent β = (4+3n)/10). Drops near and above each h_c carry "
        "both: whether the ball sticks locates h_c, and the steep rise of h' there pins it again.",
        "- Drops far above h_c mostly measure α0 (h'/h → α0), which talc drops measure directly; drops far below "
        "h_c always stick and carry almost nothing.",
        "- Indenters whose h_c are far apart in size and mass give the longest lever arm on n.",
        *_talc_note(plan),
        "",
        "What each group of drops is worth (σ(n) if it were left out; with all drops "
        f"σ(n) = {_fmt(plan.predicted['n'])}):",
        "",
        "| group | drops | σ(n) without it |",
        "|---|---|---|",
    ]
    lines += [f"| {g} | {k} | {s} |" for g, k, s in _group_effects(plan)]
    return lines


def _rate_columns(plan: Plan) -> tuple[tuple[str, ...], str, str]:
    """Names of θ, and the extra header cell and rule of m (empty with α0 constant)."""
    names = plan.request.names
    return (names, " m of α0(v) |", "---|") if "m" in names else (names, "", "")


def _errors_section(plan: Plan) -> list[str]:
    r = plan.request
    names, m_head, m_rule = _rate_columns(plan)
    lines = [
        "",
        "## Predicted standard errors",
        "",
        "| | α0 | n | ⟨k·w⟩ [J m^-(2+n) s^n] |" + m_head,
        "|---|---|---|---|" + m_rule,
        "| this plan | " + " | ".join(_fmt(plan.predicted[nm]) for nm in names) + " |",
        "| naive design, same budget | " + " | ".join(_fmt(plan.naive_stderr[nm]) for nm in names) + " |",
        "| naive / plan | " + " | ".join(_gain(plan.naive_stderr[nm], plan.predicted[nm]) for nm in names) + " |",
        "",
        f"The naive design assumed: {NAIVE_TALC_SHARE:.0%} of the budget (rounded, at least one drop) on talc, "
        "shared in turn by the indenters; the rest on the clean surface, shared evenly by the indenters, each "
        "indenter's drops evenly spaced in log h over the whole height range "
        f"({r.min_height * 1e3:g} to {r.max_height * 1e3:g} mm, both ends included).",
    ]
    if r.alpha0_rate is not None:
        m, v_ref = r.alpha0_rate
        lines += [
            "",
            f"α0 is rate dependent, α0(v) = α0 (v/v_ref)^m with m = {m:g} guessed and v_ref = {v_ref:.4g} m/s (the "
            "v_ref the fit takes on these drops, so α0 here is the fit's α0(v_ref)); the information is over "
            "(α0, n, ln⟨k·w⟩, m), the fit's own θ with --alpha0 power.",
        ]
    return lines


def _sensitivity_section(plan: Plan) -> list[str]:
    lines = [
        "",
        f"## If the guess is wrong (±{SHIFT:.0%} on n or ⟨k·w⟩)",
        "",
        "The designs are held fixed and the true rubber moved; errors predicted at the moved truth.",
        "",
        "| truth | n | ⟨k·w⟩ | plan σ(n) | naive σ(n) | plan σ(⟨k·w⟩) | naive σ(⟨k·w⟩) | plan σ(α0) | "
        "naive σ(α0) | expected stuck (plan / naive) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in plan.sensitivity:
        pl, nv = row["plan"], row["naive"]
        lines.append(
            f"| {row['scenario']} | {row['n']:.3g} | {row['kw']:.4g} | {_fmt(pl['n'])} | {_fmt(nv['n'])} | "
            f"{_fmt(pl['kw'])} | {_fmt(nv['kw'])} | {_fmt(pl['alpha0'])} | {_fmt(nv['alpha0'])} | "
            f"{row['plan_stuck']:.1f} / {row['naive_stuck']:.1f} |"
        )
    bad = [row["scenario"] for row in plan.sensitivity if row["plan"]["n"] is None]
    if bad:
        lines += ["", f"**Warning:** if the truth is {', '.join(bad)}, this plan cannot determine n (every drop "
                  "of some indenter sticks or none is near h_c); consider the robust criterion (the default) "
                  "or a pilot run."]  # fmt: skip
    return lines


def _check_section(plan: Plan) -> list[str]:
    lines: list[str] = []
    if plan.check is not None:
        c = plan.check
        names, m_head, m_rule = _rate_columns(plan)
        lines += [
            "",
            "## Check on simulated campaigns",
            "",
            f"{c['campaigns']} campaigns following this plan were drawn from the closed-form model at the guess "
            f"with the stated noise (seed {c['seed']}) and fitted by the joint fit with that error model held "
            f"fixed; {c['converged']} converged ({c['time_s']:.1f} s).",
            "",
            "| | α0 | n | ⟨k·w⟩ |" + m_head,
            "|---|---|---|---|" + m_rule,
            "| predicted stderr | " + " | ".join(_fmt(c["predicted_stderr"][nm]) for nm in names) + " |",
            "| empirical scatter (std) | " + " | ".join(_fmt(c["empirical_stderr"][nm]) for nm in names) + " |",
            "| ratio empirical/predicted | " + " | ".join(_fmt(c["ratio"][nm], 2) for nm in names) + " |",
            "| mean estimate | " + " | ".join(_fmt(c["mean"][nm], 4) for nm in names) + " |",
            "| truth | " + " | ".join(f"{c['truth'][nm]:.4g}" for nm in names) + " |",
        ]
    return lines


def _assumptions_section(seed: int | None) -> list[str]:
    lines = [
        "",
        "## Assumptions",
        "",
        "- The closed-form model of the fit (Eqs 17, 18, 22) holds, with E, ν and k as given; the predictions "
        "are first order (Fisher information), verified by `--check` on simulated campaigns.",
        "- Talc rebounds do not depend on the indenter in that model; the talc drops are shared in turn by the "
        "indenters so that the fit can show it if they do.",
        "- Clean drops are listed first: talc dust would soil the clean surface.",
        f"- Heights are rounded to 3 significant figures in mm; the predictions use the rounded heights.{_seed(seed)}",
        "",
        f"![planned drops]({FIGURE_NAME})",
        "",
    ]
    return lines


def _talc_note(plan: Plan) -> list[str]:
    if np.any(plan.design.surface == "talc"):
        return []
    return [
        "- No talc drop is planned: for this criterion the clean bounces well above h_c pin α0 as well as the "
        "same drops on talc would. Talc runs still test that α0 is the same on both surfaces; ask for them "
        "with `--optimise n,alpha0` or `--optimise d-optimal`."
    ]


def _seed(seed: int | None) -> str:
    return "" if seed is None else f" Seed of the simulations: {seed}."


def write_sheet(plan: Plan, folder: str | Path, seed: int | None = None, check: int | None = None) -> list[Path]:
    """Write plan.csv, plan.md, plan.png and plan.json into ``folder``.

    plan.json is the ``--json`` object; ``folder`` must exist. Return the paths.
    """
    import json

    out = Path(folder)
    paths = [out / CSV_NAME, out / MD_NAME, out / FIGURE_NAME, out / JSON_NAME]
    write_csv(plan, paths[0])
    paths[1].write_text(markdown(plan, seed), encoding="utf-8")
    save_figure(plan, paths[2])
    text = json.dumps(L.json_safe(plan_dict(plan, seed, check)), indent=2, ensure_ascii=False)
    paths[3].write_text(text + "\n", encoding="utf-8")
    return paths


def _f(x: float | None) -> str:
    return "   n/a" if x is None else f"{x:.3g}"


def format_plan(plan: Any) -> str:
    """Human-readable summary of a :class:`~reboundfit.plan.Plan`."""
    r, d = plan.request, plan.design
    lines = [
        f"plan: {len(d)} drops ({int(np.sum(d.surface == 'clean'))} clean, {int(np.sum(d.surface == 'talc'))} talc)"
    ]
    for j, ind in enumerate(r.indenters):
        for s in ("clean", "talc"):
            hs = d.height[(d.which == j) & (d.surface == s)]
            if len(hs):
                u, c = np.unique(hs, return_counts=True)
                shown = ", ".join(f"{h * 1e3:g}" + (f"×{n}" if n > 1 else "") for h, n in zip(u, c, strict=True))
                lines.append(f"  {ind.name:<14} {s:<5} h [mm]: {shown}")
    names = r.names
    lines += ["", f"{'predicted stderr':<28} " + " ".join(f"{nm:>9}" for nm in names)]
    for label, se in (("this plan", plan.predicted), ("naive design (same budget)", plan.naive_stderr)):
        lines.append(f"{label:<28} " + " ".join(f"{_f(se[nm]):>9}" for nm in names))
    if r.alpha0_rate is not None:
        lines.append(
            f"  (alpha0(v) = alpha0 (v/v_ref)^m, m = {r.alpha0_rate[0]:g}, v_ref = {r.alpha0_rate[1]:.4g} m/s)"
        )
    lines += ["", "if the guess is wrong (design fixed):  σ(n) plan / naive"]
    for row in plan.sensitivity[1:]:
        lines.append(f"  {row['scenario']:<14} {_f(row['plan']['n']):>9} / {_f(row['naive']['n'])}")
    if plan.check is not None:
        c = plan.check
        lines += ["", f"check: {c['converged']}/{c['campaigns']} simulated campaigns fitted ({c['time_s']:.1f} s)"]
        lines.append(f"{'':<28} " + " ".join(f"{nm:>9}" for nm in names))
        lines.append(
            f"{'empirical scatter (std)':<28} " + " ".join(f"{_f(c['empirical_stderr'][nm]):>9}" for nm in names)
        )
        lines.append(f"{'predicted':<28} " + " ".join(f"{_f(c['predicted_stderr'][nm]):>9}" for nm in names))
    return "\n".join(lines)


def series_dict(sp: SeriesPlan) -> dict[str, Any]:
    """Return a planned temperature series as JSON (temperatures in °C, heights in mm, stderr in SI)."""
    zc = L.ZERO_CELSIUS
    temps = []
    for t, req, d, se in zip(sp.temperatures, sp.requests, sp.designs, sp.alpha0_stderr, strict=True):
        di = d.information(req)
        hc = {req.indenters[int(j)].name: _mm(float(h)) for j, h in zip(d.which, di.critical_height, strict=True)}
        temps.append({"temperature_c": t - zc, "kw": req.params.kw, "critical_height_mm": hc,
                      "expected_stuck": float(di.p_stick.sum()), "alpha0_stderr": se,
                      "drops": drop_rows(req, d)})  # fmt: skip
    return {
        "temperatures_c": [t - zc for t in sp.temperatures],
        "t_ref_c": sp.t_ref - zc,
        "wlf": {"c1": sp.c1, "c2": sp.c2, "fitted": list(sp.fitted_c), "source": sp.wlf_source},
        "guess": {"alpha0": sp.guess.alpha0, "n": sp.guess.n, "kw_ref": sp.guess.kw},
        "predicted_stderr": dict(sp.predicted),
        "reasons": dict(sp.reasons),
        "per_temperature": temps,
        "check": sp.check,
        "choice": sp.choice,
    }


def format_series(sp: SeriesPlan) -> str:
    """Return the terminal summary of a planned temperature series."""
    zc = L.ZERO_CELSIUS
    if not any(sp.fitted_c):
        how = f"held at {sp.wlf_source}"
    else:
        how = f"{sp.wlf_source}: the fitted ones guessed from the paper's T_g = −68 °C"
    lines = [
        f"Temperature series: {len(sp.temperatures)} temperatures, T_ref = {sp.t_ref - zc:g} °C; WLF C1 = "
        f"{sp.c1:.4g}, C2 = {sp.c2:.4g} K ({how})",
        "Predicted standard errors of the series fit:",
    ]
    lines.insert(1, f"Guess: α0 = {sp.guess.alpha0:g} at every T, n = {sp.guess.n:g}, ⟨k·w⟩_ref = {sp.guess.kw:g}")
    units = {"n": "", "kw_ref": " J m^-(2+n) s^n", "c1": "", "c2": " K"}
    for nm, se in sp.predicted.items():
        lines.append(f"  {nm:7s} " + (f"{se:.3g}{units[nm]}" if se is not None else f"null ({sp.reasons[nm]})"))
    if sp.check is not None:
        c = sp.check
        lines.append(f"--check: {c['converged']} of {c['campaigns']} simulated series fitted (seed {c['seed']}); "
                     "simulated σ (simulated/predicted):")  # fmt: skip
        for nm, sd in c["empirical_stderr"].items():
            if sd is not None:
                lines.append(f"  {nm:7s} {sd:.3g}{units[nm]} ({c['ratio'][nm]:.2f})")
    if sp.choice is not None:
        lines += _choice_lines(sp.choice, units)
    for t, req, d, se in zip(sp.temperatures, sp.requests, sp.designs, sp.alpha0_stderr, strict=True):
        di = d.information(req)
        a0 = f"{se:.3g}" if se is not None else "null (not determined)"
        lines.append(f"\nT = {t - zc:g} °C: {len(d)} drops, ⟨k·w⟩(T) = {req.params.kw:.4g}, σ(α0) = {a0}, "
                     f"expected stuck {di.p_stick.sum():.1f}")  # fmt: skip
        groups: dict[tuple[str, str], list[str]] = {}
        for j, s, h in zip(d.which, d.surface, d.height, strict=True):
            groups.setdefault((req.indenters[int(j)].name, str(s)), []).append(f"{_mm(float(h)):g}")
        for (nm, s), hs in groups.items():
            lines.append(f"  {nm} {s}: " + ", ".join(hs) + " mm")
    return "\n".join(lines)


def _choice_lines(choice: dict[str, Any], units: dict[str, str]) -> list[str]:
    """Return the terminal lines of a chosen series: which temperatures, and why (before/after)."""
    c = choice["candidates_c"]

    def temps(ts: list[float]) -> str:
        return ", ".join(f"{t:g}" for t in ts) + " °C"

    lines = [
        f"Chosen: {choice['n_temperatures']} of {len(c)} candidate temperatures ({c[0]:g} to {c[-1]:g} °C): "
        f"{temps(choice['chosen_c'])}",
        f"  why: {choice['criterion']} of the series' shared parameters",
        f"  evenly spaced instead: {temps(choice['evenly_spaced_c'])}",
        "  predicted σ, evenly spaced → chosen:",
    ]
    for nm, after in choice["after"].items():
        before = choice["before"][nm]
        if before is None and after is None:
            continue
        shown = [f"{x:.3g}" if x is not None else "null" for x in (before, after)]
        lines.append(f"    {nm:7s} {shown[0]} → {shown[1]}{units[nm]}")
    lines += [f"  note: {note}" for note in choice["notes"]]
    return lines
