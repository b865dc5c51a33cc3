"""The paper's closed-form model applied to an indenter and a parameter set.

Thin conveniences over the pure equation modules (:mod:`~reboundfit.equations.heights`,
:mod:`~reboundfit.equations.heights`), in the manner of lmfit's ``lineshapes`` beside its
models: the equations stay pure, this module binds them to
:class:`~reboundfit.catalog.Indenter` and :class:`~reboundfit.params.ParameterSet`.

Registry of the closed-form models: each declares its parameters and their units.

In the manner of nanite's model registry: every model names the parameters it
takes with their SI units, and ``tests/test_units.py`` checks each
declaration against the single table :data:`reboundfit.units.PARAMETERS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from reboundfit import validate as v
from reboundfit.catalog import Indenter
from reboundfit.equations import heights, impact
from reboundfit.equations import heights as critical
from reboundfit.equations.heights import critical_height, rebound_height
from reboundfit.params import ParameterSet
from reboundfit.units import HERTZ_CONSTANT_PAPER, STANDARD_GRAVITY


@dataclass(frozen=True)
class ModelSpec:
    """A closed-form model of the paper.

    Attributes
    ----------
    name
        Short identifier.
    equations
        The paper's equation numbers it implements.
    parameters
        ``(name, unit)`` of each fitted or material parameter it takes.
    function
        The pure function that evaluates it.
    """

    name: str
    equations: str
    parameters: tuple[tuple[str, str], ...]
    function: Callable[..., object]


MODELS: dict[str, ModelSpec] = {
    m.name: m
    for m in (
        ModelSpec(
            "critical_height",
            "17",
            (
                ("radius", "m"),
                ("mass", "kg"),
                ("elastic_constant", "Pa"),
                ("alpha0", "1"),
                ("n", "1"),
                ("kw", "J m^-(2+n) s^n"),
            ),
            critical.critical_height,
        ),
        ModelSpec(
            "rebound_height",
            "22",
            (("drop_height", "m"), ("h_c", "m"), ("alpha0", "1"), ("n", "1")),
            heights.rebound_height,
        ),
        ModelSpec(
            "rebound_height_energy",
            "18, 20",
            (
                ("drop_height", "m"),
                ("mass", "kg"),
                ("radius", "m"),
                ("elastic_constant", "Pa"),
                ("alpha0", "1"),
                ("n", "1"),
                ("kw", "J m^-(2+n) s^n"),
            ),
            heights.rebound_height_energy,
        ),
        ModelSpec(
            "drag_work",
            "16",
            (
                ("drop_height", "m"),
                ("mass", "kg"),
                ("radius", "m"),
                ("elastic_constant", "Pa"),
                ("alpha0", "1"),
                ("n", "1"),
                ("kw", "J m^-(2+n) s^n"),
            ),
            impact.drag_work,
        ),
        ModelSpec("master_curve", "25", (("alpha0", "1"), ("n", "1"), ("beta", "1")), heights.master_curve),
        ModelSpec("psi_relation", "19", (("n", "1"), ("psi", "1")), heights.psi_from_n),
        ModelSpec("beta_relation", "26", (("n", "1"), ("beta", "1")), heights.beta_from_n),
        ModelSpec(
            "adhesion_energy",
            "17 (w = kw/k)",
            (("kw", "J m^-(2+n) s^n"), ("k", "m^-n s^n"), ("w", "J m^-2")),
            lambda kw, k: kw / k,
        ),
    )
}


def _eq17_args(indenter: Indenter, params: ParameterSet) -> dict[str, float]:
    return {
        "mass": indenter.mass,
        "radius": indenter.radius,
        "elastic_constant": params.elastic_constant,
        "alpha0": params.alpha0,
        "n": params.n,
        "kw": params.kw,
    }


def indenter_critical_height(
    indenter: Indenter,
    params: ParameterSet,
    *,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    g: float = STANDARD_GRAVITY,
) -> float:
    """Critical height h_c [m] of ``indenter`` on the rubber ``params`` (Eq 17)."""
    return float(critical_height(**_eq17_args(indenter, params), g=g, hertz_constant=hertz_constant))


def rebound_curve(
    indenter: Indenter,
    params: ParameterSet,
    drop_heights: ArrayLike,
    *,
    hertz_constant: float = HERTZ_CONSTANT_PAPER,
    g: float = STANDARD_GRAVITY,
) -> v.FloatArray:
    """Rebound heights h' [m] of ``indenter`` dropped from ``drop_heights`` [m] (Eq 22)."""
    h = v.positive("drop_height", drop_heights)
    hc = indenter_critical_height(indenter, params, hertz_constant=hertz_constant, g=g)
    return np.asarray(rebound_height(h, hc, params.alpha0, params.n), dtype=float)


def default_height_grid(critical: float, num: int = 25) -> v.FloatArray:
    """Log-spaced drop heights [m] from 0.5·h_c to 30·h_c, with h_c itself included."""
    hc = float(v.positive("critical_height", critical))
    grid = np.sort(np.append(np.geomspace(0.5 * hc, 30.0 * hc, num), hc))
    # np.unique would import numpy.ma (~7 ms of `rebound predict`); adjacent duplicates are all there can be.
    out: v.FloatArray = grid[np.r_[True, grid[1:] != grid[:-1]]]
    return out
