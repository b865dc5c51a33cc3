"""reboundfit: reduce ball-rebound experiments on rubber.

The library is SI inside: every function takes and returns metres, kilograms,
seconds, pascals and joules. Units appear only at the edges (CSV column
suffixes, CLI flags, reports).

The physics follows Barquins & Charmet's energy-balance theory of the rebound of
a rigid ball on a rubber surface (the "seed paper"). Heavy dependencies
(scipy, pandas, lmfit, matplotlib) are imported only inside the functions that
need them, so ``import reboundfit`` stays light.
"""

from reboundfit.errors import DomainError, InputError, ReboundError


def __getattr__(name: str) -> str:
    # importlib.metadata costs ~30 ms; only pay it when the version is asked for.
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("reboundfit")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            return "0+unknown"
    raise AttributeError(f"module 'reboundfit' has no attribute {name!r}")


__all__ = ["DomainError", "InputError", "ReboundError", "__version__"]
