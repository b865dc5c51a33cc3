"""``rebound plan``: design a campaign before the first drop.

:mod:`~reboundfit.plan.information` gives the expected Fisher information of a drop
under the joint fit's likelihood, :mod:`~reboundfit.plan.design` chooses surfaces and
heights, :mod:`~reboundfit.plan.sheet` writes the measurement sheet (plan.csv,
plan.md, a figure) and :mod:`~reboundfit.plan.design` verifies the promised errors
on simulated campaigns.  Every call into the rest of reboundfit goes through ``_links``.
"""

from __future__ import annotations

from reboundfit.plan.design import (
    Criterion,
    Design,
    Plan,
    PlanRequest,
    naive_design,
    optimise,
    parse_criterion,
    parse_targets,
    plan_campaign,
)
from reboundfit.plan.information import drop_information, standard_errors

__all__ = [
    "Criterion",
    "Design",
    "Plan",
    "PlanRequest",
    "drop_information",
    "naive_design",
    "optimise",
    "parse_criterion",
    "parse_targets",
    "plan_campaign",
    "standard_errors",
]
