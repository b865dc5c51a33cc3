"""One table of parameter names and units: every parameter the package exposes is checked against it."""

import inspect
from pathlib import Path

import pytest

from reboundfit.equations.model import MODELS
from reboundfit.params import FIELDS, PAPER
from reboundfit.units import PARAMETERS

#: The seven parameters the brief names, with the units a user will read in every report.
EXPECTED = {
    "alpha0": "1",
    "h_c": "m",
    "kw": "J m^-(2+n) s^n",
    "w": "J m^-2",
    "n": "1",
    "beta": "1",
    "psi": "1",
}


def test_table_has_the_seven_named_parameters_with_their_units():
    for name, unit in EXPECTED.items():
        assert PARAMETERS[name].unit == unit


@pytest.mark.parametrize("model", list(MODELS.values()), ids=list(MODELS))
def test_every_model_declares_parameters_from_the_table(model):
    for name, unit in model.parameters:
        assert name in PARAMETERS, f"{model.name}: '{name}' is not in the parameter table"
        assert PARAMETERS[name].unit == unit, f"{model.name}: unit of {name}"


@pytest.mark.parametrize("model", list(MODELS.values()), ids=list(MODELS))
def test_model_functions_take_the_declared_parameters(model):
    # Each declared parameter (h_c is called critical_height in signatures) must be a parameter of the function,
    # except the derived ones a model reports rather than takes.
    sig = set(inspect.signature(model.function).parameters)
    derived = {"beta", "psi", "w"}
    for name, _ in model.parameters:
        if name in derived:
            continue
        arg = "critical_height" if name == "h_c" else name
        assert arg in sig, (model.name, name)


def test_parameter_set_serialises_every_field_with_the_table_unit():
    d = PAPER.to_dict()
    for name in (*FIELDS, "w", "beta", "psi"):
        assert d[name]["unit"] == PARAMETERS[name].unit, name


def test_symbols_and_descriptions_are_present():
    for info in PARAMETERS.values():
        assert info.symbol and info.description and info.unit


SAMPLE = sorted((Path(__file__).resolve().parents[1] / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))


def test_joint_fit_parameters_carry_the_table_units():
    from reboundfit.fitting.joint import fit_joint
    from reboundfit.simulation.closed_form import sample_like_campaign

    d = fit_joint(
        sample_like_campaign(),
        young_modulus=PAPER.young_modulus,
        poisson=PAPER.poisson,
        k=PAPER.k,
        intervals="covariance",
    ).to_dict()
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):
        assert d["parameters"][name]["unit"] == PARAMETERS[name].unit, name


def test_fit_report_json_carries_the_table_units():
    from reboundfit.run.fit import run_fit

    rep = run_fit(SAMPLE, out=None, plots=False).to_dict()
    for name in ("alpha0", "n", "kw", "w", "beta", "psi", "n_from_psi", "n_from_beta", "young_modulus", "poisson", "k"):
        table_name = "n" if name.startswith("n_from") else name
        assert rep[name]["unit"] == PARAMETERS[table_name].unit, name


def test_the_notebook_parameters_table_carries_the_table_units():
    from reboundfit.run.fit import run_fit

    table = run_fit(SAMPLE, out=None, plots=False).parameters
    for name in table.index:
        assert table.loc[name, "unit"] == PARAMETERS["n" if name.startswith("n_from") else name].unit, name
