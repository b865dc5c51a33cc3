"""Names and captions of the ``rebound fit`` figures, in report order (shared by the figures and report.md).

Formatting shared by the reports and the figures: numbers with their error, report order, and
user-supplied names made safe for Markdown, HTML and matplotlib's mathtext.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from reboundfit.catalog import CATALOG
from reboundfit.outputs import finite_or_none

#: Characters with a meaning inside a Markdown line (emphasis, code, links, tables, strike-through).
#: Parentheses need no escape once brackets are escaped (no link can start); "<" and ">" are HTML-escaped.
_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]|~])")


def format_pm(value: Any, stderr: Any = None, scale: float = 1.0) -> str:
    """``value ± stderr`` rounded to the stderr's second significant digit (``—`` for no value)."""
    value, stderr = finite_or_none(value), finite_or_none(stderr)
    if value is None:
        return "—"
    value *= scale
    if stderr is None or stderr <= 0:
        return f"{value:.4g}"
    stderr *= scale
    decimals = max(0, 1 - math.floor(math.log10(stderr)))
    if abs(value) >= 1e5 or decimals > 8:
        return f"{value:.4g} ± {stderr:.2g}"
    return f"{value:.{decimals}f} ± {stderr:.{decimals}f}"


def fmt_g(x: Any, digits: int = 4) -> str:
    """``x`` to ``digits`` significant digits, ``—`` for None or non-finite."""
    x = finite_or_none(x)
    return "—" if x is None else f"{x:.{digits}g}"


def fmt_pct(x: Any) -> str:
    """Return a fraction as a whole percentage, ``—`` for None."""
    x = finite_or_none(x)
    return "—" if x is None else f"{x:.0%}"


def fmt_mm(value: Any, stderr: Any = None) -> str:
    """Return a length [m] shown in mm, with its error."""
    return format_pm(value, stderr, 1e3)


#: Short words for the code that starts a null's reason (``no_adhesion: ...``), in report tables.
NULL_TAGS = {"no_adhesion": "no adhesion", "at_bound": "at a bound", "underdetermined": "not determined"}


def null_tag(reason: str | None) -> str:
    """``—`` for a null value, with a short reason when one is known: ``— (no adhesion)``."""
    if not reason:
        return "—"
    tag = NULL_TAGS.get(reason.split(":", 1)[0].strip())
    return "—" if tag is None else f"— ({tag})"


def indenter_order(indenters: dict[str, Any]) -> list[str]:
    """Names in report order: Table I's first (in its order), then the others by diameter, mass, name."""
    order = list(CATALOG)

    def key(name: str) -> tuple[int, float, float, str]:
        if name in order:
            return (order.index(name), 0.0, 0.0, name)
        ind = indenters[name]
        return (len(order), ind.diameter, ind.mass, name)

    return sorted(indenters, key=key)


def md_text(s: Any) -> str:
    """User text (an indenter or file name) shown literally in Markdown and in the HTML it renders to.

    HTML is escaped (``<script>`` stays text), Markdown punctuation is backslash-escaped (no table
    cell break at ``|``, no code span, no link or image from brackets), and a ``scheme:`` such as
    ``javascript:`` cannot become an autolink since ``<`` is escaped.  Line breaks become spaces.
    """
    text = " ".join(str(s).split())
    return _MD_SPECIAL.sub(r"\\\1", html.escape(text, quote=False))


def plain_label(s: Any) -> str:
    """User text for a matplotlib label, shown literally: ``$`` escaped so that mathtext never parses it."""
    return str(s).replace("$", r"\$")


FIGURE_CAPTIONS: dict[str, str] = {
    "fig4_rebound": "Rebound height h' against drop height h for each indenter on the clean surface (filled "
    "circles: bounced; open: stuck, at h' = 0), with the shared model of the joint fit (solid, coloured), the "
    "paper's procedure (black dashes, drawn over the solid line: where the two agree the dashes run along it), "
    "the talc line h' = α0·h (dotted) and the measured h_c (tick on the h axis); last "
    "panel: the talc runs (cf. the paper's Fig 4).",
    "fig5_critical_height": "Critical height h_c against the diameter of curvature D, log-log: measured h_c of "
    "the geometrically similar balls (filled) and of the other indenters (open, left out of the regression), "
    "with error bars of ±σ in ln h_c as the joint fit assumes it; left of each, the bracket the clean drops give "
    "(highest stuck to lowest bounced drop height); right of each, the joint fit's shared-model h_c (crosses, "
    "± standard error); the regression of slope ψ (Eq 19) with its ±1 standard-error band (cf. Fig 5).",
    "fig6_constant_curvature": "h'/h against h for indenters of the same diameter of curvature, with the joint "
    "fit's curves, the same model for other masses (grey) and the asymptote α0 (cf. Fig 6).",
    "fig7_constant_mass": "h'/h against h for indenters of the same mass, with the joint fit's curves, the same "
    "model for other diameters (grey) and the asymptote α0 (cf. Fig 7).",
    "fig8_master_curve": "Master curve of Eq 25, log-log: (α0·h − h')/h_c against h/h_c for every clean bounce "
    "(α0 from talc, measured h_c), with the regression of slope β (Eq 26) and Eq 25 with the joint fit "
    "(cf. Fig 8).",
    "residuals": "Residuals: (a) the joint fit's normalised residuals against drop height (talc, clean "
    "rebounds, stuck drops, measured h_c), with ±2 bands; (b) the master-curve regression's residuals in ln.",
}

#: Captions of the opt-in models' figures (``--bulk-loss viscoelastic``, ``--model dynamics``).
MODEL_FIGURE_CAPTIONS: dict[str, str] = {
    "bulk_loss_talc": (
        "Talc rebounds h'/h against the drop height: the constant α0 (dashed) and the viscoelastic "
        "α0(h) = e(√(2gh))² of the fitted dissipative constant A (Müller & Pöschel's Padé e(v), one line per indenter)."
    ),
    "dynamics_residuals": (
        "Normalised residuals (h' − model)/σ of the talc and clean rebounds under the closed-form model "
        "(left) and the time-resolved dynamics fitted with --model dynamics (right)."
    ),
}


#: Plain-text symbols of the reported parameters (report.md and the terminal summary).
PARAMETER_SYMBOLS: dict[str, str] = {
    "alpha0": "α0",
    "n": "n",
    "kw": "⟨k·w⟩",
    "w": "w",
    "beta": "β",
    "psi": "ψ",
    "resilience_percent": "R",
    "restitution": "e0",
}
#: A parameter's entry in report.json when nothing is estimated (read only).
EMPTY_PARAMETER: Mapping[str, None] = MappingProxyType({"value": None, "stderr": None, "ci_low": None, "ci_high": None})


def short_float(x: float) -> str:
    """Return a float as the CSV outputs write it: the shortest ``repr`` of ``x`` rounded to 15 significant digits.

    A value computed in SI from a unit at the edge (``33.6 mm * 1e-3``) carries noise in its 17th digit
    (``0.033600000000000005``); 15 digits drop it and change any value by less than 5e-15 relative.
    """
    return repr(float(f"{x:.15g}"))
