"""The typed result of the joint fit (analysis B), read by attribute by the report and the figures.

:class:`JointFit` holds every number of :func:`reboundfit.fitting.joint.fit_joint`; its
:meth:`JointFit.to_dict` is the JSON form of ``report.json``'s ``joint_fit`` (SI, no NaN).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from reboundfit.campaign.data import Campaign
from reboundfit.diagnostics import Diagnostic, ReboundError
from reboundfit.fitting.procedure import ProcedureResult
from reboundfit.outputs import json_safe
from reboundfit.params import ParameterSet
from reboundfit.settings import FitSettings
from reboundfit.units import PARAMETERS

if TYPE_CHECKING:
    import lmfit

    from reboundfit.fitting.variants import BulkLossFit, DynamicFit

#: Names of θ in the shared model (``kw`` is fitted as its log).
THETA_NAMES = ("alpha0", "n", "kw")
#: Parameters reported by the joint fit, in report order.
REPORTED = ("alpha0", "n", "kw", "w", "beta", "psi")
#: The testers' numbers derived from α0 (ISO 4662, ASTM D7121): rebound resilience 100·α0 [%] and e0 = √α0 [1].
TESTER_NAMES = ("resilience_percent", "restitution")


@dataclass(frozen=True)
class JointParameter:
    """One reported parameter: value, standard error and 95 % interval (SI, ``None`` when unknown).

    ``reason`` says why ``value`` is None when the fit ran but did not determine it: it starts with the
    code (``no_adhesion: ...``, ``at_bound: ...``, ``underdetermined: ...``); None when there is a value.
    ``conditional_on`` names the parameters that sit at a bound of the fit's range (reported null): this
    parameter's stderr and interval hold them there, so they are conditional on that bound, not
    unconditional measurements (empty when nothing is at a bound).
    """

    value: float | None
    stderr: float | None
    ci_low: float | None
    ci_high: float | None
    unit: str
    reason: str | None = None
    conditional_on: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """``{"value", "stderr", "ci_low", "ci_high", "unit", "reason", "conditional_on"}``."""
        return {**asdict(self), "conditional_on": list(self.conditional_on)}


#: Verdicts of :class:`AdhesionTest`.
ADHESION_VERDICTS = ("adhesion", "no_adhesion", "not_tested")


@dataclass(frozen=True)
class AdhesionTest:
    """Does the campaign show adhesion?  The adhesive model (Eq 22, h_c > 0) against h' = α0·h.

    Attributes
    ----------
    verdict
        ``"adhesion"`` (h_c = 0 rejected, or direct evidence: stuck drops or measured h_c),
        ``"no_adhesion"`` (h_c = 0 not rejected: the adhesive parameters are reported null) or
        ``"not_tested"`` (no clean-surface bounce, or ⟨k·w⟩ held by the user).
    method
        ``"chibar2"`` (likelihood ratio against the χ̄² mixture), ``"direct"`` (stuck drops or measured
        h_c: the null model gives them zero likelihood) or ``"none"``.
    statistic, df, p_value, level
        LR = 2(ln L_adhesive − ln L_null) [1], the number of tested parameters (⟨k·w⟩, and n when it is
        fitted), the χ̄² p-value and the level below which adhesion is declared (None when not tested).
    neg2_loglik_adhesive, neg2_loglik_null
        −2 ln L of the two fits (σ of the rebounds profiled at each model's θ), up to a common constant.
    alpha0_null, alpha0_null_stderr
        α0 of the null model h' = α0·h fitted to every bounce, talc and clean [1].
    reason
        One sentence for a reader.
    """

    verdict: str
    method: str
    statistic: float | None
    df: int | None
    p_value: float | None
    level: float | None
    neg2_loglik_adhesive: float | None
    neg2_loglik_null: float | None
    alpha0_null: float | None
    alpha0_null_stderr: float | None
    reason: str

    def __post_init__(self) -> None:
        if self.verdict not in ADHESION_VERDICTS:
            raise ValueError(f"adhesion verdict must be one of {ADHESION_VERDICTS}, got {self.verdict!r}")

    @property
    def absent(self) -> bool:
        """True when the data do not support adhesion (the adhesive parameters are null)."""
        return self.verdict == "no_adhesion"

    def to_dict(self) -> dict[str, Any]:
        """``report.json``'s ``"adhesion"`` (no NaN)."""
        return json_safe(asdict(self))


@dataclass(frozen=True)
class Correlation:
    """Correlation matrix of the estimated θ components (``names`` index both axes)."""

    names: list[str]
    matrix: list[list[float]]


@dataclass(frozen=True)
class IndenterFit:
    """Per-indenter numbers of the shared model (lengths [m], masses [kg])."""

    indenter: str
    diameter_m: float
    mass_kg: float
    critical_height_fitted_m: float | None
    critical_height_fitted_stderr_m: float | None
    critical_height_measured_m: float | None
    n_clean: int
    n_stuck: int
    n_talc: int
    n_critical: int
    residual_rms: float | None
    #: Why ``critical_height_fitted_m`` is None (``no_adhesion: ...``, ``at_bound: ...``), else None.
    critical_height_fitted_reason: str | None = None


@dataclass(frozen=True)
class Residual:
    """One observation's residual (``value_m`` data − model [m], ``normalized`` over σ)."""

    block: str
    indenter: str
    source: str
    row: int
    drop_height_m: float | None
    value_m: float | None
    normalized: float | None


class Residuals(Sequence[Residual]):
    """The residual of every observation, one array per column (SI): ``residuals[k]`` is a :class:`Residual`.

    Columnar because a big campaign has one residual per drop: 10^5-10^6 small objects cost
    seconds to make and a large part of the memory.  Iterating or indexing gives
    :class:`Residual` objects (``None`` where a number is not finite, or not defined: the drop
    height of a critical height), as the list that this replaces did.

    Attributes
    ----------
    block, indenter, source
        Object arrays of str: ``talc``, ``clean``, ``stuck`` or ``critical``; the indenter; the input file.
    row
        1-based data row in ``source`` (int).
    drop_height_m, value_m, normalized
        h [m] (NaN for a critical height), data − model [m] and the residual over its σ (floats).
    """

    #: The columns, in the order of :class:`Residual`'s fields.
    COLUMNS = ("block", "indenter", "source", "row", "drop_height_m", "value_m", "normalized")
    __slots__ = ("block", "drop_height_m", "indenter", "normalized", "row", "source", "value_m")

    def __init__(self, block, indenter, source, row, drop_height_m, value_m, normalized) -> None:
        self.block = np.asarray(block, dtype=object)
        self.indenter = np.asarray(indenter, dtype=object)
        self.source = np.asarray(source, dtype=object)
        self.row = np.asarray(row, dtype=int)
        self.drop_height_m = np.asarray(drop_height_m, dtype=float)
        self.value_m = np.asarray(value_m, dtype=float)
        self.normalized = np.asarray(normalized, dtype=float)
        if len({len(getattr(self, c)) for c in self.COLUMNS}) > 1:
            raise ValueError("residuals: columns have different lengths")

    @classmethod
    def from_rows(cls, rows: Iterable[Residual]) -> Residuals:
        """Return the columns of a sequence of :class:`Residual` (``None`` becomes NaN)."""
        rows = list(rows)

        def floats(name: str) -> np.ndarray:
            return np.array([np.nan if getattr(r, name) is None else getattr(r, name) for r in rows], dtype=float)

        return cls(
            [r.block for r in rows],
            [r.indenter for r in rows],
            [r.source for r in rows],
            np.array([r.row for r in rows], dtype=int),
            floats("drop_height_m"),
            floats("value_m"),
            floats("normalized"),
        )

    def __len__(self) -> int:
        return len(self.row)

    @overload
    def __getitem__(self, k: int) -> Residual: ...
    @overload
    def __getitem__(self, k: slice) -> list[Residual]: ...
    def __getitem__(self, k):
        if isinstance(k, slice):
            return list(self._rows(k))
        n = len(self)
        if not -n <= k < n:
            raise IndexError("residual index out of range")
        k = k + n if k < 0 else k
        return next(self._rows(slice(k, k + 1)))

    def __iter__(self) -> Iterator[Residual]:
        return self._rows(slice(None))

    def _rows(self, sel: slice) -> Iterator[Residual]:
        return map(
            Residual,
            self.block[sel].tolist(),
            self.indenter[sel].tolist(),
            self.source[sel].tolist(),
            self.row[sel].tolist(),
            finite_list(self.drop_height_m[sel]),
            finite_list(self.value_m[sel]),
            finite_list(self.normalized[sel]),
        )

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Residuals):
            return len(self) == len(other) and all(
                np.array_equal(getattr(self, c), getattr(other, c), equal_nan=getattr(self, c).dtype == float)
                for c in self.COLUMNS
            )
        if isinstance(other, Sequence) and not isinstance(other, str):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Residuals({len(self)} observations)"

    def to_list(self) -> list[dict[str, Any]]:
        """One dict per observation (``asdict`` of each :class:`Residual`)."""
        return [asdict(r) for r in self]


def finite_list(x: np.ndarray) -> list[float | None]:
    """``x`` as Python floats, ``None`` where not finite."""
    x = np.asarray(x, dtype=float)
    out: list[float | None] = x.tolist()
    for j in np.flatnonzero(~np.isfinite(x)).tolist():
        out[j] = None
    return out


@dataclass(frozen=True)
class FreeHeight:
    """A free h_c of the free-h_c variant [m]."""

    value: float
    stderr: float | None
    at_bound: bool


@dataclass(frozen=True)
class FreeHcComparison:
    """The variant with one free h_c per indenter, compared with the shared model (Δ = free − shared)."""

    success: bool
    aic: float
    bic: float
    chi2: float
    chi2_red: float | None
    nvarys: int
    delta_aic: float
    delta_bic: float
    lr_pvalue: float | None
    lr_dof: int
    alpha0: float | None
    n: float | None
    critical_heights: dict[str, FreeHeight]
    critical_height_lower_bounds_m: dict[str, float]
    kw_implied: dict[str, float | None]
    pull_vs_shared: dict[str, float | None]
    verdict: str


@dataclass(frozen=True)
class BootstrapSummary:
    """How the bootstrap intervals were made."""

    resamples: int
    converged: int
    seed: int
    std: dict[str, float | None]
    time_s: float


def tester_parameters(alpha0: JointParameter) -> dict[str, JointParameter]:
    """Derive the testers' resilience R = 100·α0 [%] and restitution e0 = √α0 [1] from α0.

    Parameters
    ----------
    alpha0
        The fitted bulk resilience α0 = h'/h on talc [1] (Eqs 18, 22).

    Returns
    -------
    dict
        ``{"resilience_percent", "restitution"}`` as :class:`JointParameter`: stderr by the delta method
        (σ_R = 100·σ_α0, σ_e = σ_α0 / (2√α0)), the 95 % interval mapped from α0's (both maps increase);
        None with α0's reason when α0 has no value, an interval end None where √ is undefined (α0 end < 0).
    """
    unit_r, unit_e = (PARAMETERS[nm].unit for nm in TESTER_NAMES)
    a0 = alpha0.value
    if a0 is None or not math.isfinite(a0) or a0 <= 0:
        why = alpha0.reason or "underdetermined: α0 has no positive value"
        return {
            "resilience_percent": JointParameter(None, None, None, None, unit_r, why),
            "restitution": JointParameter(None, None, None, None, unit_e, why),
        }
    se, lo, hi = alpha0.stderr, alpha0.ci_low, alpha0.ci_high

    def root(x: float | None) -> float | None:
        return None if x is None or not x >= 0 else math.sqrt(x)

    def pct(x: float | None) -> float | None:
        return None if x is None else 100.0 * x

    return {
        "resilience_percent": JointParameter(100.0 * a0, pct(se), pct(lo), pct(hi), unit_r),
        "restitution": JointParameter(
            math.sqrt(a0), None if se is None else se / (2.0 * math.sqrt(a0)), root(lo), root(hi), unit_e
        ),
    }


@dataclass
class JointFit:
    """Result of :func:`~reboundfit.fitting.joint.fit_joint` (SI).

    Attributes
    ----------
    success, message
        Whether the fit converged, and how.
    fitted
        Names of the parameters actually fitted (of alpha0, n, kw).
    fixed
        Parameters held at an assumed value because the data cannot determine them.
    parameters
        :class:`JointParameter` of alpha0, n, kw, w, beta, psi.
    covariance
        3×3 covariance of θ = (α0, n, ln⟨k·w⟩) (NaN where not estimated).
    correlation
        Correlation of the estimated components, or None.
    chi2, chi2_red, chi2_gaussian, chi2_blocks, ndata, nvarys, aic, bic
        Fit statistics (see :mod:`reboundfit.fitting.joint`).
    indenters, residuals
        Per indenter and per observation.
    free_hc
        The free-h_c variant, or None.
    adhesion
        :class:`AdhesionTest`: with ``no_adhesion`` the numbers are those of h' = α0·h and n, ⟨k·w⟩,
        w, β, ψ and every fitted h_c are None with the reason.
    warnings
        Everything a reader should know (bounds, singular covariances, excluded rows...).
    young_modulus, poisson, k
        The fixed material constants of the call.
    """

    success: bool
    message: str
    fitted: list[str]
    fixed: dict[str, float]
    parameters: dict[str, JointParameter]
    interval_method: str
    covariance: np.ndarray
    correlation: Correlation | None
    chi2: float
    chi2_red: float | None
    chi2_gaussian: float
    chi2_blocks: dict[str, float]
    ndata: int
    nvarys: int
    aic: float
    bic: float
    indenters: list[IndenterFit]
    residuals: Residuals
    free_hc: FreeHcComparison | None
    warnings: list[Diagnostic]
    young_modulus: float
    poisson: float
    k: float
    error_model: dict[str, Any] = field(default_factory=dict)
    bootstrap: BootstrapSummary | None = None
    timing_s: dict[str, float] = field(default_factory=dict)
    #: The adhesion verdict (None only for results made before it existed).
    adhesion: AdhesionTest | None = None
    #: −2 ln L at the reported point (rebound σ profiled; up to a constant), for likelihood ratios.
    neg2_loglik: float | None = None
    #: The likelihood at the fitted error model and where the fit ended (θ, which components varied,
    #: their bounds): what :func:`lmfit_minimizer` refits.  Not part of ``to_dict``.
    problem: Any = field(default=None, repr=False, compare=False)
    theta: np.ndarray | None = field(default=None, repr=False, compare=False)
    vary: np.ndarray | None = field(default=None, repr=False, compare=False)
    theta_bounds: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)
    #: The rebound heights' likelihood: ``{"kind": "gaussian" | "student_t", "nu": ν or None}``.
    likelihood: dict[str, Any] = field(default_factory=dict)
    #: Rows flagged as outliers and the fit without them (α0, n, ⟨k·w⟩ with stderr), or None.
    without_outliers: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.residuals, Residuals):  # a list of Residual, as before the columns
            self.residuals = Residuals.from_rows(self.residuals)
        if "alpha0" in self.parameters:
            self.parameters = {**self.parameters, **tester_parameters(self.parameters["alpha0"])}

    def value(self, name: str) -> float | None:
        """Fitted value of ``name`` (alpha0, n, kw, w, beta, psi), or None."""
        return self.parameters[name].value

    def stderr(self, name: str) -> float | None:
        """Return the standard error of ``name``, or None."""
        return self.parameters[name].stderr

    def parameter_set(self) -> ParameterSet | None:
        """Return the fitted rubber as a :class:`ParameterSet` (None unless α0, n and ⟨k·w⟩ all have values)."""
        a0, n, kw = (self.value(x) for x in THETA_NAMES)
        if a0 is None or n is None or kw is None:
            return None
        return ParameterSet(self.young_modulus, self.poisson, a0, n, self.k, kw, name="joint fit")

    def indenter(self, name: str) -> IndenterFit | None:
        """Return the per-indenter row of ``name``, or None (a lookup table, not a search: M lookups cost M, not M²)."""
        index = self.__dict__.get("_indenter_index")
        if index is None or index[0] is not self.indenters or index[1] != len(self.indenters):
            index = (self.indenters, len(self.indenters), {r.indenter: r for r in reversed(self.indenters)})
            self.__dict__["_indenter_index"] = index
        return index[2].get(name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict in SI units; non-finite numbers are None.

        Keys: ``success``, ``message``, ``fitted``, ``fixed``, ``parameters``, ``interval_method``,
        ``confidence_level``, ``correlation``, ``chi2``, ``chi2_red``, ``ndata``, ``nvarys``, ``aic``,
        ``bic``, ``indenters``, ``residuals`` (one row per observation; a bounce's censoring term is
        counted in ``chi2_blocks["bounce"]`` rather than listed; for ``stuck`` rows ``value_m`` is
        h − h_c and ``normalized`` the censoring residual sqrt(−2 ln Φ) ≥ 0), ``free_hc``,
        ``warnings`` (``{"code", "message"}``), ``material`` (E, ν, k of the call), ``adhesion``
        (:meth:`AdhesionTest.to_dict`), then, for
        bootstrap intervals, ``bootstrap``, and ``chi2_gaussian``, ``chi2_blocks``, ``error_model``
        (the σ used), ``timing_s``, ``likelihood`` and ``without_outliers``.
        """
        out: dict[str, Any] = {
            "success": bool(self.success),
            "message": self.message,
            "fitted": list(self.fitted),
            "fixed": dict(self.fixed),
            "parameters": {nm: p.to_dict() for nm, p in self.parameters.items()},
            "interval_method": self.interval_method,
            "confidence_level": 0.95,
            "correlation": None if self.correlation is None else asdict(self.correlation),
            "chi2": self.chi2,
            "chi2_red": self.chi2_red,
            "ndata": self.ndata,
            "nvarys": self.nvarys,
            "aic": self.aic,
            "bic": self.bic,
            "indenters": [asdict(r) for r in self.indenters],
            "residuals": self.residuals.to_list(),
            "free_hc": None if self.free_hc is None else asdict(self.free_hc),
            "warnings": [w.to_dict() for w in self.warnings],
            "material": {"young_modulus": self.young_modulus, "poisson": self.poisson, "k": self.k},
        }
        if self.bootstrap is not None:
            out["bootstrap"] = asdict(self.bootstrap)
        out["adhesion"] = None if self.adhesion is None else self.adhesion.to_dict()
        out["chi2_gaussian"] = self.chi2_gaussian
        out["chi2_blocks"] = dict(self.chi2_blocks)
        out["error_model"] = dict(self.error_model)
        out["timing_s"] = dict(self.timing_s)
        out["likelihood"] = dict(self.likelihood)
        out["without_outliers"] = self.without_outliers
        return json_safe(out)


# --- lmfit views ----------------------------------------------------------------------------------------

#: The derived parameters of the joint fit as lmfit expressions of alpha0, n, kw and the fixed k.
LMFIT_EXPRESSIONS = {"w": "kw / k", "beta": "(4 + 3*n) / 10", "psi": "-10 / (6 - 3*n)"}


def lmfit_parameters(fit: JointFit) -> Any:
    """Return the physical parameters of a joint fit as an :class:`lmfit.Parameters`.

    ``alpha0`` [1], ``n`` [1] and ``kw`` [J m^-(2+n) s^n] with their values, standard errors,
    correlations, bounds and ``vary`` as fitted (a held or unidentified parameter has ``vary`` False
    and no stderr); ``k`` [m^-n s^n] fixed; ``w`` [J m^-2], ``beta`` and ``psi`` as expressions
    (Eqs 19, 26, w = ⟨k·w⟩/k) carrying the fit's standard errors.  A parameter the fit reports as null
    is left out (lmfit has no "not measured").
    """
    import lmfit

    params = lmfit.Parameters()
    params.add("k", value=fit.k, vary=False)
    lo, hi = fit.theta_bounds if fit.theta_bounds is not None else (None, None)
    names = [nm for nm in THETA_NAMES if fit.value(nm) is not None]
    for j, nm in enumerate(THETA_NAMES):
        p = fit.parameters[nm]
        if nm not in names:
            continue
        bounds: dict[str, float] = {}
        if lo is not None and hi is not None:
            a, b = float(lo[j]), float(hi[j])
            bounds = {"min": math.exp(a), "max": math.exp(b)} if nm == "kw" else {"min": a, "max": b}
        params.add(nm, value=p.value, vary=nm in fit.fitted and p.stderr is not None, **bounds)
        params[nm].stderr = p.stderr
    for nm, expr in LMFIT_EXPRESSIONS.items():
        if fit.value(nm) is not None and all(x in names for x in ("n", "kw")):
            params.add(nm, expr=expr)
            params[nm].stderr = fit.stderr(nm)
    if fit.correlation is not None:
        c = fit.correlation
        for i, pa in enumerate(c.names):
            if pa in params and params[pa].stderr is not None:
                params[pa].correl = {
                    pb: float(c.matrix[i][k])
                    for k, pb in enumerate(c.names)
                    if pb != pa and pb in params and params[pb].stderr is not None
                }
    return params


def lmfit_minimizer(fit: JointFit) -> Any:
    """Return an :class:`lmfit.Minimizer` of the joint fit's likelihood over ``alpha0``, ``n`` and ``kw``.

    Its residuals are the fit's normalised residuals at the fitted error model (σ held), so
    ``-0.5·Σr²`` is the log-likelihood: ``Minimizer.minimize()`` refits,
    ``lmfit.conf_interval(mini, out, prob_func=lr_prob)`` profiles (:func:`lr_prob`: lmfit's default F
    test does not suit censoring residuals), and ``Minimizer.emcee(is_weighted=True)`` samples the
    posterior under flat priors within the bounds.  Parameters held or not identified by the fit stay
    fixed.  With σ held, these errors are conditional on the error model: the report's stderr also
    carry the uncertainty of the estimated σ_abs and σ_rel.

    Raises
    ------
    ValueError
        If the fit kept no likelihood (it did not converge to a point with α0, n and ⟨k·w⟩).
    """
    import lmfit

    if fit.problem is None or fit.theta is None:
        raise ValueError("this joint fit kept no likelihood to refit (nothing was fitted)")
    prob, base = fit.problem, np.asarray(fit.theta, dtype=float).copy()
    params = lmfit_parameters(fit)

    def resid(p: Any) -> np.ndarray:
        th = base.copy()
        for j, nm in enumerate(THETA_NAMES):
            if nm in p:
                th[j] = math.log(p[nm].value) if nm == "kw" else p[nm].value
        return prob.evaluate(th[None, :], jacobian=False)[0][0]

    return lmfit.Minimizer(resid, params, scale_covar=False, nan_policy="raise")


def lr_prob(best: Any, new: Any) -> float:
    """Return the ``prob_func`` of :func:`lmfit.conf_interval` for this likelihood: a likelihood-ratio test.

    lmfit's default F test scales Δχ² by χ²/(N − p), which assumes every residual is a Gaussian one; the
    joint fit's censoring residuals (≈ 0 for drops far from h_c) would make its intervals too narrow.
    Here Δχ² = −2 Δln L is referred to χ² with one degree of freedom per parameter held.
    """
    from scipy.special import chdtr

    nfix = max(int(best.nvarys) - int(new.nvarys), 1)
    return float(chdtr(nfix, max(float(new.chisqr) - float(best.chisqr), 0.0)))


# --- the result of a whole fit -------------------------------------------------------------------------


@dataclass
class FitResult:
    """Everything ``rebound fit`` computed (SI): the numbers, and their lmfit views.

    :class:`~reboundfit.run.fit.FitReport` adds the tables, figures, files and displays of a report.

    Attributes
    ----------
    files
        The input files, as given.
    campaign
        The data read.
    procedure
        Analysis A (the paper's procedure).
    joint
        Analysis B, or ``None`` if it could not run (see ``joint_error``).
    young_modulus, poisson, k
        Material inputs [Pa], [1], [m^-n s^n].
    warnings
        Reader and orchestration warnings (the analyses' own notes live in their results).
    timings
        Seconds spent per stage: ``read``, ``procedure``, ``joint``, ``plots``, ``write``.
    figure_files
        ``{figure name: [paths relative to the output folder]}`` once written.
    """

    files: list[str]
    campaign: Campaign
    procedure: ProcedureResult
    joint: JointFit | None
    joint_error: str | None
    young_modulus: float
    poisson: float
    k: float
    bootstrap: int
    seed: int
    warnings: list[Diagnostic] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    figure_files: dict[str, list[str]] = field(default_factory=dict)
    figure_notes: list[str] = field(default_factory=list)
    out: str | None = None
    #: ``--bulk-loss viscoelastic``: the A fit beside the constant α0 (None when not asked or not possible).
    bulk_loss: BulkLossFit | None = None
    bulk_loss_error: str | None = None
    #: ``--model dynamics``: the dynamics-fidelity refit beside the closed form.
    dynamics: DynamicFit | None = None
    dynamics_error: str | None = None
    #: Bounce-sequence inputs: the errors-in-variables fit and the naive pairs fit beside it
    #: (:class:`reboundfit.fitting.sequence.SequenceFit`); None for drops files.
    sequence: Any = None
    sequence_naive: Any = None
    config: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    #: The settings of the run (``config`` is them in the TOML grammar).
    settings: FitSettings = field(default_factory=FitSettings)

    def joint_parameter(self, name: str) -> float | None:
        """Value of a joint-fit parameter, or None."""
        return None if self.joint is None else self.joint.value(name)

    def joint_parameter_set(self) -> ParameterSet | None:
        """Return the shared-model parameter set of the joint fit, if α0, n and ⟨k·w⟩ are all known."""
        a0, n, kw = (self.joint_parameter(nm) for nm in ("alpha0", "n", "kw"))
        if a0 is None or n is None or kw is None:
            return None
        try:
            return ParameterSet(
                young_modulus=self.young_modulus,
                poisson=self.poisson,
                k=self.k,
                name="joint fit",
                alpha0=a0,
                n=n,
                kw=kw,
            )
        except ReboundError:
            return None

    def something_fitted(self) -> bool:
        """Return True if either analysis estimated at least one quantity."""
        p = self.procedure
        if any(e.value is not None for e in (p.alpha0, p.kw, p.psi, p.beta)):
            return True
        return bool(self.joint and self.joint.fitted)

    @property
    def params(self) -> lmfit.Parameters:
        """The joint fit's α0, n, ⟨k·w⟩ (and w, β, ψ as expressions) as an :class:`lmfit.Parameters`.

        Values, stderr, correlations, bounds and ``vary`` as fitted
        (:func:`reboundfit.fitting.result.lmfit_parameters`).

        Raises
        ------
        ReboundError
            If there is no joint fit.
        """
        return lmfit_parameters(self._joint_or_raise())

    def fit_report(self, **kws: Any) -> str:
        """Lmfit's ``fit_report`` of :attr:`params`, under a header with the method and fit statistics.

        ``kws`` go to :func:`lmfit.fit_report` (e.g. ``min_correl=0.3``).
        """
        import lmfit

        joint = self._joint_or_raise()
        head = [
            "[[Fit Statistics]]",
            f"    # fitting method   = {self.method}",
            f"    # data points      = {joint.ndata}",
            f"    # variables        = {joint.nvarys}",
            f"    chi-square         = {joint.chi2:.8g}",
            f"    reduced chi-square = {joint.chi2_red if joint.chi2_red is None else f'{joint.chi2_red:.8g}'}",
            f"    Akaike info crit   = {joint.aic:.8g}",
            f"    Bayesian info crit = {joint.bic:.8g}",
        ]
        return "\n".join(head) + "\n" + lmfit.fit_report(self.params, **kws)

    def minimizer(self) -> lmfit.Minimizer:
        """Return an :class:`lmfit.Minimizer` of the joint likelihood (σ held at the fitted error model).

        The path to lmfit's tools::

            from reboundfit.fitting.result import lr_prob

            mini = result.minimizer()
            out = mini.minimize(method="least_squares")
            ci = lmfit.conf_interval(mini, out, p_names=["n"], sigmas=[1, 2], prob_func=lr_prob)

        See :func:`reboundfit.fitting.result.lmfit_minimizer`.
        """
        return lmfit_minimizer(self._joint_or_raise())

    def emcee(
        self, steps: int = 1000, nwalkers: int = 32, burn: int = 300, thin: int = 1, seed: int = 0, **kws: Any
    ) -> lmfit.minimizer.MinimizerResult:
        """Sample the joint likelihood with emcee (``pip install reboundfit[mcmc]``), through lmfit.

        Flat priors inside the fit's bounds, σ held at the fitted error model; the result's
        ``flatchain`` holds the samples of the varied parameters (α0, n, ``kw`` [J m^-(2+n) s^n]) and
        ``params`` their medians with half the 16-84 % spread as stderr.  ``kws`` go to
        :meth:`lmfit.Minimizer.emcee`.

        Raises
        ------
        ReboundError
            If there is no joint fit, or emcee is not installed.
        """
        from importlib.util import find_spec

        if find_spec("emcee") is None:
            raise ReboundError(
                "emcee is not installed: pip install 'reboundfit[mcmc]' (or pip install emcee)"
            ) from None
        mini = self.minimizer()
        return mini.emcee(
            steps=steps, nwalkers=nwalkers, burn=burn, thin=thin, is_weighted=True, seed=seed, progress=False, **kws
        )

    @property
    def uvars(self) -> dict[str, Any]:
        """α0 [1], n [1] and ⟨k·w⟩ [J m^-(2+n) s^n] as correlated :mod:`uncertainties` values (name → UFloat).

        From the joint fit's covariance of θ = (α0, n, ln⟨k·w⟩) carried to ⟨k·w⟩ = exp(θ₂) by the delta
        method (J = diag(1, 1, ⟨k·w⟩), C' = J C Jᵀ), so any expression of them carries the covariance to
        first order: ``u = result.uvars; w = u["kw"] / result.k`` (w [J m^-2]), ``(4 + 3*u["n"]) / 10``
        (β, Eq 26), or Eq 17's h_c with :mod:`uncertainties.umath` (the stderr equals the delta method's
        with the same covariance; tests/test_report_html.py checks all three).  Their standard errors are
        the report's.  A parameter that was held, not identified, at a bound or without a finite
        variance is left out (never filled in); with no converged joint fit the dict is empty.
        """
        from uncertainties import correlated_values

        joint = self.joint
        if joint is None or not joint.success:
            return {}
        cov = np.asarray(joint.covariance, dtype=float)
        idx = [
            j
            for j, nm in enumerate(THETA_NAMES)
            if nm in joint.fitted
            and joint.value(nm) is not None
            and joint.stderr(nm) is not None
            and np.isfinite(cov[j, j])
            and cov[j, j] > 0
        ]
        sub = cov[np.ix_(idx, idx)]
        if not idx or not np.all(np.isfinite(sub)):
            return {}
        values = np.array([float(joint.value(THETA_NAMES[j])) for j in idx])  # type: ignore[arg-type]
        jac = np.diag([values[i] if THETA_NAMES[j] == "kw" else 1.0 for i, j in enumerate(idx)])
        names = [THETA_NAMES[j] for j in idx]
        return dict(zip(names, correlated_values(values, jac @ sub @ jac.T, tags=names), strict=True))

    def _joint_or_raise(self) -> JointFit:
        if self.joint is None:
            raise ReboundError(f"no joint fit to show: {self.joint_error or 'nothing was fitted'}")
        return self.joint

    @property
    def method(self) -> str:
        """The method of the fit in words: the joint fit's likelihood, intervals, error model, convergence."""
        joint = self.joint
        if joint is None:
            return "the paper's procedure only (no joint fit: " + (self.joint_error or "nothing to fit") + ")"
        kind = (joint.error_model or {}).get("kind", "?")
        return f"joint maximum likelihood (Eqs 17, 22), {joint.interval_method} intervals, {kind} error model, " + (
            "converged" if joint.success else "NOT converged"
        )
