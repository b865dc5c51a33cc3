"""reboundfit: reduce ball-rebound experiments on rubber.

The library is SI inside: every function takes and returns metres, kilograms,
seconds, pascals and joules. Units appear only at the edges (CSV column
suffixes, CLI flags, reports).

Notebook use: :func:`reboundfit.fit` (DataFrames or CSV paths → a :class:`FitResult` with pandas
tables and figures), :func:`reboundfit.fit_batch` (several samples, on any executor),
:func:`reboundfit.predict` and :func:`reboundfit.simulate`; they live in :mod:`reboundfit.api`,
imported on first use.

The physics follows Barquins & Charmet's energy-balance theory of the rebound of
a rigid ball on a rubber surface (the "seed paper"). Heavy dependencies
(scipy, pandas, lmfit, matplotlib) are imported only inside the functions that
need them, so ``import reboundfit`` stays light.
"""

from reboundfit.diagnostics import DomainError, InputError, ReboundError

#: Names of the notebook API, imported from reboundfit.api on first use (numpy and the fit code load then).
_API = ("fit", "fit_batch", "predict", "simulate", "FitResult", "FitReport", "BatchRun")


def __getattr__(name: str) -> object:
    if name in _API:
        from reboundfit import api

        return getattr(api, name)
    # importlib.metadata costs ~30 ms; only pay it when the version is asked for.
    if name == "__version__":
        from reboundfit.provenance import version

        return version()
    raise AttributeError(f"module 'reboundfit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API, "__version__"})


__all__ = [
    "BatchRun",
    "DomainError",
    "FitReport",
    "FitResult",
    "InputError",
    "ReboundError",
    "__version__",
    "fit",
    "fit_batch",
    "predict",
    "simulate",
]
