"""One experiment across temperatures: the crack law shifted by WLF (issue 23).

The series fit shares n and ⟨k·w⟩_ref between the temperatures, fits α0 at each temperature, and fits or
holds the WLF constants C1, C2 at T_ref (:mod:`reboundfit.equations.viscoelastic`)::

    θ_T = (α0_T, n, ln⟨k·w⟩_ref + n·ln10·log10 a_T(T; C1, C2))

How (one stacked problem, Gaussian likelihood):

1. each temperature is first fitted alone (:func:`~reboundfit.fitting.joint.fit_joint`, n and ⟨k·w⟩ free):
   its error model (σ_abs, σ_rel of the rebounds, σ of a measured h_c, the censoring scale) is then held;
2. the residuals of every temperature (:class:`~reboundfit.fitting.likelihood.Problem`, σ at that fit's model)
   are stacked and minimised over φ = (α0_1 … α0_m, n, ln⟨k·w⟩_ref, C1, C2) by least squares, the Jacobian by
   the chain rule from each problem's analytic one;
3. the covariance of φ is ``(Σ Gᵢᵀ Cᵢ⁻¹ Gᵢ)⁻¹``, Cᵢ the covariance of temperature i's own fit (which carries
   the uncertainty of its estimated σ) and Gᵢ = ∂θᵢ/∂φ; the Gauss-Newton ``(JᵀJ)⁻¹`` of the stacked problem
   when some Cᵢ is missing or singular; intervals are ±1.96σ (⟨k·w⟩_ref on its log);
4. ``temperature_inconsistent``: for each temperature, n and ⟨k·w⟩ of that temperature alone are freed
   (⟨k·w⟩ only when the shift has spare degrees of freedom) and the drop of χ² is tested against χ²(dof)
   at 0.001/m (Bonferroni over the m temperatures; calibrated in ``benchmarks/temperature_series.py``).

α0 is constant in v at each temperature; the Student-t likelihood, the outlier screen and the
power-law α0 of the single fit are not applied here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reboundfit.campaign.data import Campaign, ErrorModel
from reboundfit.diagnostics import DiagnosticLog, InputError
from reboundfit.equations.contact import elastic_constant
from reboundfit.equations.viscoelastic import ZERO_CELSIUS, constants_at, log10_shift
from reboundfit.fitting.joint import fit_joint
from reboundfit.fitting.likelihood import Problem, build_problem
from reboundfit.params import PAPER
from reboundfit.units import Z95

LN10 = math.log(10.0)
#: Family-wise false-alarm level of ``temperature_inconsistent`` (split over the temperatures): 0.001, not
#: 0.01, because the likelihood-ratio test is anticonservative here (σ of each temperature held from its own
#: fit); the rate measured on correct-model series is in docs/temperature.md (benchmarks/temperature_series.py).
INCONSISTENT_LEVEL = 0.001
#: Names of the shared parameters after the α0 of each temperature in φ.
SHARED = ("n", "lnkw_ref", "c1", "c2")


@dataclass
class SeriesParameter:
    """A reported parameter of the series: value, stderr and 95 % interval (SI; None with ``reason``)."""

    value: float | None
    stderr: float | None
    ci_low: float | None
    ci_high: float | None
    unit: str
    fitted: bool
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """``{"value", "stderr", "ci_low", "ci_high", "unit", "fitted", "reason"}``."""
        return dict(self.__dict__)


@dataclass
class TemperatureSeriesFit:
    """The result of :func:`fit_temperature_series` (temperatures in K inside; °C in :meth:`to_dict`)."""

    temperatures: list[float]
    t_ref: float
    parameters: dict[str, SeriesParameter]
    alpha0: list[SeriesParameter]
    covariance: np.ndarray  # of φ = (α0_1..α0_m, n, ln kw_ref, C1, C2), zeros for held entries
    fitted: np.ndarray  # bool mask over φ
    phi: np.ndarray
    chi2: float
    ndata: int
    per_temperature: list[dict[str, Any]]
    indenters: dict[str, tuple[float, float]]  # name -> (radius [m], mass [kg])
    young_modulus: float
    poisson: float
    k: float
    wlf_source: str
    log: DiagnosticLog = field(default_factory=DiagnosticLog)
    #: ``"own"`` (Σ Gᵢᵀ Cᵢ⁻¹ Gᵢ from each temperature's own covariance) or ``"gauss-newton"`` ((JᵀJ)⁻¹).
    covariance_method: str = "gauss-newton"

    def to_dict(self) -> dict[str, Any]:
        """report.json's ``"temperature_series"`` (SI; temperatures in °C, named ``_c``)."""
        names = [f"alpha0@{t - ZERO_CELSIUS:g}" for t in self.temperatures] + list(SHARED)
        return {
            "parameters": {nm: p.to_dict() for nm, p in self.parameters.items()},
            "temperatures_c": [t - ZERO_CELSIUS for t in self.temperatures],
            "alpha0": [
                {"temperature_c": t - ZERO_CELSIUS} | a.to_dict()
                for t, a in zip(self.temperatures, self.alpha0, strict=True)
            ],
            "covariance": {
                "names": names,
                "values": self.phi.tolist(),
                "matrix": self.covariance.tolist(),
                "fitted": self.fitted.tolist(),
            },
            "wlf": self.wlf_source,
            "covariance_method": self.covariance_method,
            "chi2": self.chi2,
            "ndata": self.ndata,
            "per_temperature": self.per_temperature,
            "indenters": {nm: {"radius_m": r, "mass_kg": m} for nm, (r, m) in self.indenters.items()},
            "young_modulus": self.young_modulus,
            "poisson": self.poisson,
            "k": self.k,
            "warnings": self.log.to_list(),
        }


@dataclass
class _Stack:
    """The stacked problem: one Problem per temperature, and which entries of φ are free."""

    problems: list[Problem]
    temps: np.ndarray  # [K]
    t_ref: float
    free: np.ndarray  # bool over φ (+ the two extras of an inconsistency test)
    extra: int = -1  # temperature whose own n and ln kw offsets are the last two entries of φ

    def residuals(self, phi: np.ndarray, jac: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Return the stacked residuals and their Jacobian over the free entries of φ."""
        m = len(self.problems)
        n, lnkw, c1, c2 = phi[m : m + 4]
        x = self.temps - self.t_ref
        lg = -c1 * x / (c2 + x)
        rs, js = [], []
        for i, prob in enumerate(self.problems):
            dn, dk = (phi[m + 4], phi[m + 5]) if i == self.extra else (0.0, 0.0)
            theta = np.array([[phi[i], n + dn, lnkw + n * LN10 * lg[i] + dk]])
            r, jj = prob.evaluate(theta, jacobian=jac)
            rs.append(r[0])
            if not jac:
                continue
            assert jj is not None  # asked for
            j = jj[0]
            full = np.zeros((r.shape[1], len(phi)))
            full[:, i] = j[:, 0]
            full[:, m] = j[:, 1] + j[:, 2] * LN10 * lg[i]
            full[:, m + 1] = j[:, 2]
            full[:, m + 2] = j[:, 2] * n * LN10 * (-x[i] / (c2 + x[i]))
            full[:, m + 3] = j[:, 2] * n * LN10 * (c1 * x[i] / (c2 + x[i]) ** 2)
            if i == self.extra:
                full[:, m + 4] = j[:, 1]
                full[:, m + 5] = j[:, 2]
            js.append(full[:, self.free])
        r = np.concatenate(rs)
        return r, (np.concatenate(js) if jac else None)


def _solve(stack: _Stack, phi0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Minimise the stacked χ² over the free entries; return (φ, χ², J at the minimum)."""
    from scipy.optimize import least_squares

    phi = phi0.copy()
    f = stack.free

    def fun(z: np.ndarray) -> np.ndarray:
        phi[f] = z
        r, _ = stack.residuals(phi, jac=False)
        return np.where(np.isfinite(r), r, 1e6)

    def jac(z: np.ndarray) -> np.ndarray:
        phi[f] = z
        _, j = stack.residuals(phi)
        assert j is not None  # asked for
        return np.where(np.isfinite(j), j, 0.0)

    z0 = np.clip(phi0[f], lo[f] + 1e-9, hi[f] - 1e-9)
    sol = least_squares(fun, z0, jac=jac, bounds=(lo[f], hi[f]), x_scale="jac", max_nfev=500)
    phi[f] = sol.x
    r, j = stack.residuals(phi)
    assert j is not None  # asked for
    return phi.copy(), float(r @ r), j


def group_by_temperature(campaigns: Sequence[tuple[float, Campaign]]) -> list[tuple[float, list[Campaign]]]:
    """Return the campaigns grouped by temperature [K], in increasing temperature."""
    groups: dict[float, list[Campaign]] = {}
    for t, c in campaigns:
        groups.setdefault(round(float(t), 6), []).append(c)
    return sorted(groups.items())


def _own_fit(c: Campaign, where: str, young_modulus: float, poisson: float, k: float) -> dict[str, Any]:
    """Fit one temperature alone: its error model and starting values (n, ln kw free)."""
    jf = fit_joint(c, young_modulus=young_modulus, poisson=poisson, k=k, intervals="covariance", compare_free_hc=False)
    em = jf.error_model or {}

    def val(key: str, default: float) -> float:
        x = em.get(key)
        x = x.get("value") if isinstance(x, dict) else x
        return float(x) if isinstance(x, (int, float)) and x > 0 else default

    d = ErrorModel()
    errors = ErrorModel(
        rebound_abs=val("sigma_abs_m", d.rebound_abs),
        rebound_rel=val("sigma_rel", d.rebound_rel),
        critical_rel=val("critical_rel", d.critical_rel),
        censor_rel=val("censor_rel", d.critical_rel),
        sigma_from="observed",
    )
    p = jf.parameters
    a0 = p["alpha0"].value
    if a0 is None:
        raise InputError(f"{where}: α0 could not be fitted (talc drops needed at every temperature)")
    return {
        "errors": errors,
        "alpha0": float(a0),
        "n": p["n"].value,
        "kw": p["kw"].value,
        "n_stderr": p["n"].stderr,
        "kw_ci": (p["kw"].ci_low, p["kw"].ci_high),
        "cov": np.asarray(jf.covariance, dtype=float),
    }


def _wlf_setup(
    temps: np.ndarray, t_ref: float | None, c1: float | None, c2: float | None, t_g: float | None
) -> tuple[float, float, float, np.ndarray, str]:
    """Return (T_ref [K], C1 start, C2 start [K], which of (C1, C2) are fitted, where they came from)."""
    t_ref = float(np.median([temps.min(), temps.max()])) if t_ref is None else float(t_ref)
    if t_g is not None:
        if c1 is not None or c2 is not None:
            raise InputError("give the WLF constants (--wlf-c1/--wlf-c2) or T_g (--wlf-tg-c), not both")
        a, b = constants_at(t_ref, t_g)
        return (
            t_ref,
            a,
            b,
            np.array([False, False]),
            f"universal constants (17.44, 51.6 K) at T_g = {t_g - ZERO_CELSIUS:g} °C",
        )
    fit_c = np.array([c1 is None, c2 is None])
    free_shape = int(fit_c.sum())
    if len(temps) < 2 + free_shape:
        raise InputError(
            f"{len(temps)} temperatures cannot fit {free_shape} WLF constant(s) with ⟨k·w⟩_ref: give --wlf-c1 and "
            "--wlf-c2, or --wlf-tg-c (the universal constants at T_g), or measure more temperatures"
        )
    a0, b0 = constants_at(t_ref, PAPER_TG)
    src = "fitted" if fit_c.all() else ("given" if not fit_c.any() else "C1 " + ("fitted" if fit_c[0] else "given"))
    return t_ref, a0 if c1 is None else float(c1), b0 if c2 is None else float(c2), fit_c, src


#: T_g of the paper's rubber [K] (−68 °C): only the start of fitted WLF constants.
PAPER_TG = -68.0 + ZERO_CELSIUS


def fit_temperature_series(
    campaigns: Sequence[tuple[float, Campaign]],
    *,
    young_modulus: float = PAPER.young_modulus,
    poisson: float = PAPER.poisson,
    k: float = PAPER.k,
    t_ref: float | None = None,
    c1: float | None = None,
    c2: float | None = None,
    t_g: float | None = None,
) -> TemperatureSeriesFit:
    """Fit one experiment across temperatures: shared n, ⟨k·w⟩_ref; α0 per temperature; WLF (Eqs 6-7, 17, 22).

    Parameters
    ----------
    campaigns
        ``(T [K], campaign)`` pairs; campaigns at the same T are pooled.
    young_modulus, poisson, k
        E [Pa], ν [1] and the crack prefactor k [m^-n s^n] (w = ⟨k·w⟩/k), the same at every T.
    t_ref
        Reference temperature [K] (default: the middle of the series, ``(T_min + T_max)/2``).
    c1, c2
        WLF constants at T_ref ([1], [K]) held at these values; None: fitted.
    t_g
        Glass temperature [K]: hold the universal constants converted to T_ref (not with c1, c2).

    Raises
    ------
    InputError
        Fewer than two temperatures, a temperature without talc drops, or more WLF constants to fit than
        the temperatures determine.
    """
    groups = group_by_temperature(campaigns)
    if len(groups) < 2:
        raise InputError("a temperature series needs at least two temperatures (temperature_c)")
    temps = np.array([t for t, _ in groups])
    t_ref, c1_0, c2_0, fit_c, src = _wlf_setup(temps, t_ref, c1, c2, t_g)
    K = float(elastic_constant(young_modulus, poisson))
    log = DiagnosticLog()
    own, probs, cs = [], [], []
    for t, cl in groups:
        if len(cl) > 1:
            raise InputError(f"{len(cl)} samples at {t - ZERO_CELSIUS:g} °C: pool their drops into one sample folder")
        c = cl[0]
        o = _own_fit(c, f"T = {t - ZERO_CELSIUS:g} °C", young_modulus, poisson, k)
        prob = build_problem(c, K, o["errors"], "shared")
        n0, kw0 = o["n"] or 0.55, o["kw"] or PAPER.kw
        own.append(o)
        probs.append(prob.reweighted(np.array([[o["alpha0"], n0, math.log(kw0)]]), o["errors"]))
        cs.append(c)
    m = len(groups)
    ns = [o["n"] for o in own if o["n"] is not None]
    n0 = float(np.median(ns)) if ns else 0.55
    lnkws = [
        math.log(o["kw"]) - n0 * LN10 * float(log10_shift(t, t_ref, c1_0, c2_0))
        for o, t in zip(own, temps, strict=True)
        if o["kw"] is not None
    ]
    lnkw0 = float(np.median(lnkws)) if lnkws else math.log(PAPER.kw)
    phi0 = np.array([o["alpha0"] for o in own] + [n0, lnkw0, c1_0, c2_0, 0.0, 0.0])
    lo = np.array([1e-6] * m + [0.02, -60.0, 0.05, max(1.0, t_ref - temps.min() + 1.0), -50, -5])
    hi = np.array([1.0] * m + [3.0, 60.0, 200.0, 2000.0, 50, 5])
    free = np.array([True] * (m + 2) + list(fit_c) + [False, False])
    stack = _Stack(probs, temps, t_ref, free)
    phi, chi2, jac = _solve(stack, phi0, lo, hi)
    cov, cov_method = _own_information(own, phi, stack), "own"
    if cov is None:
        cov, cov_method = _covariance(jac, free, log), "gauss-newton"
    at_bound = free & ((phi <= lo + 1e-6 * (hi - lo)) | (phi >= hi - 1e-6 * (hi - lo)))
    params, alpha0 = _report(phi, cov, free, at_bound, m, t_ref, log)
    per_t = _consistency(stack, phi, chi2, lo, hi, own, log)
    ind = {nm: (i.radius, i.mass) for c in cs for nm, i in c.indenters.items()}
    return TemperatureSeriesFit(
        [float(t) for t in temps], t_ref, params, alpha0, cov, free[: m + 4], phi[: m + 4], chi2,
        int(sum(p.n_obs for p in probs)), per_t, ind, young_modulus, poisson, k, src, log, cov_method,
    )  # fmt: skip


def _covariance(jac: np.ndarray, free: np.ndarray, log: DiagnosticLog) -> np.ndarray:
    """Return the Gauss-Newton covariance (JᵀJ)⁻¹ of φ's first entries (zeros where held; NaN if singular)."""
    size = len(free) - 2
    cov = np.zeros((size, size))
    idx = np.flatnonzero(free[:size])
    jtj = jac[:, : len(idx)].T @ jac[:, : len(idx)]
    try:
        sub = np.linalg.inv(jtj)
        if not np.all(np.isfinite(sub)) or np.any(np.diag(sub) <= 0) or np.linalg.cond(jtj) > 1e14:
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError:
        log.add("underdetermined", "the temperature series does not determine every shared parameter (singular JᵀJ)")
        sub = np.full((len(idx), len(idx)), np.nan)
    cov[np.ix_(idx, idx)] = sub
    return cov


def _own_information(own: list[dict[str, Any]], phi: np.ndarray, stack: _Stack) -> np.ndarray | None:
    """Return the covariance of φ from each temperature's own covariance Cᵢ: (Σ Gᵢᵀ Cᵢ⁻¹ Gᵢ)⁻¹, Gᵢ = ∂θᵢ/∂φ.

    Each Cᵢ (of its α0, n, ln⟨k·w⟩ fitted alone) carries the uncertainty of that temperature's estimated σ,
    which the stacked problem holds; None when some Cᵢ is not a finite positive-definite 3×3 matrix.
    """
    m = len(own)
    size = m + 4
    n, c1, c2 = phi[m], phi[m + 2], phi[m + 3]
    info = np.zeros((size, size))
    for i, o in enumerate(own):
        c = o["cov"]
        if c.shape != (3, 3) or not np.all(np.isfinite(c)) or np.any(np.linalg.eigvalsh(c) <= 0):
            return None
        x = stack.temps[i] - stack.t_ref
        g = np.zeros((3, size))
        g[0, i] = 1.0
        g[1, m] = 1.0
        g[2, m], g[2, m + 1] = LN10 * (-c1 * x / (c2 + x)), 1.0
        g[2, m + 2], g[2, m + 3] = n * LN10 * (-x / (c2 + x)), n * LN10 * c1 * x / (c2 + x) ** 2
        info += g.T @ np.linalg.inv(c) @ g
    idx = np.flatnonzero(stack.free[:size])
    sub = info[np.ix_(idx, idx)]
    if np.linalg.cond(sub) > 1e14:
        return None
    cov = np.zeros((size, size))
    cov[np.ix_(idx, idx)] = np.linalg.inv(sub)
    return cov


def _param(x: float, var: float, unit: str, fitted: bool, at_bound: bool, log_scale: bool = False) -> SeriesParameter:
    """Return one reported parameter (an interval on ln x with ``log_scale``); None and a reason where unknown."""
    if not fitted:
        return SeriesParameter(x, None, None, None, unit, False, "held: given, not measured")
    if at_bound:
        return SeriesParameter(None, None, None, None, unit, True, "at_bound: the fit ran to a bound; not determined")
    if not np.isfinite(var) or var <= 0:
        return SeriesParameter(None, None, None, None, unit, True, "underdetermined: the series does not determine it")
    se = math.sqrt(var)
    if log_scale:
        v = math.exp(x)
        return SeriesParameter(v, v * se, v * math.exp(-Z95 * se), v * math.exp(Z95 * se), unit, True)
    return SeriesParameter(x, se, x - Z95 * se, x + Z95 * se, unit, True)


def _report(
    phi: np.ndarray, cov: np.ndarray, free: np.ndarray, at_bound: np.ndarray, m: int, t_ref: float, log: DiagnosticLog
) -> tuple[dict[str, SeriesParameter], list[SeriesParameter]]:
    """Return the shared parameters (n, kw_ref, c1, c2, t_ref_c) and the α0 of each temperature."""
    units = {"n": "1", "lnkw_ref": "J m^-(2+n) s^n", "c1": "1", "c2": "K"}
    out: dict[str, SeriesParameter] = {}
    for j, nm in enumerate(SHARED):
        i = m + j
        p = _param(phi[i], cov[i, i], units[nm], bool(free[i]), bool(at_bound[i]), log_scale=nm == "lnkw_ref")
        if p.reason and p.reason.startswith(("at_bound", "underdetermined")):
            log.add(p.reason.split(":")[0], f"temperature series: {nm.replace('lnkw_ref', 'kw_ref')}: {p.reason}")
        out["kw_ref" if nm == "lnkw_ref" else nm] = p
    out["t_ref_c"] = SeriesParameter(t_ref - ZERO_CELSIUS, None, None, None, "°C", False, "chosen, not measured")
    alpha0 = [_param(phi[i], cov[i, i], "1", True, bool(at_bound[i])) for i in range(m)]
    return out, alpha0


def _consistency(
    stack: _Stack,
    phi: np.ndarray,
    chi2: float,
    lo: np.ndarray,
    hi: np.ndarray,
    own: list[dict[str, Any]],
    log: DiagnosticLog,
) -> list[dict[str, Any]]:
    """Test each temperature against the shift: free its own n (and ⟨k·w⟩ when the shift has spare dof)."""
    from scipy.special import chdtrc

    m = len(stack.problems)
    spare = m - 1 - int(stack.free[m + 2 : m + 4].sum())  # temperatures beyond what ln kw_ref, C1, C2 absorb
    level = INCONSISTENT_LEVEL / m
    rows = []
    for i, t in enumerate(stack.temps):
        extra = np.zeros(len(phi), dtype=bool)
        extra[-2] = True
        extra[-1] = spare > 0
        sub = _Stack(stack.problems, stack.temps, stack.t_ref, stack.free | extra, extra=i)
        _, chi2_i, _ = _solve(sub, phi, lo, hi)
        dof = int(extra.sum())
        drop = max(chi2 - chi2_i, 0.0)
        p = float(chdtrc(dof, drop))
        t_c = float(t - ZERO_CELSIUS)
        o = own[i]
        rows.append({"temperature_c": t_c, "own_n": o["n"], "own_kw": o["kw"], "own_kw_ci": list(o["kw_ci"]),
                     "chi2_drop": drop, "dof": dof, "p_value": p})  # fmt: skip
    bad = sorted((r for r in rows if r["p_value"] < level), key=lambda r: -r["chi2_drop"])
    if bad:
        w = bad[0]
        also = (
            "; freeing " + ", ".join(f"{r['temperature_c']:g} °C" for r in bad[1:]) + " instead also helps"
            if bad[1:]
            else ""
        )
        log.add(
            "temperature_inconsistent",
            f"T = {w['temperature_c']:g} °C disagrees with the WLF shift of the others most: freeing its own "
            f"{'n and ⟨k·w⟩' if w['dof'] == 2 else 'n'} lowers χ² by {w['chi2_drop']:.1f} "
            f"(p = {w['p_value']:.2g} < {level:.2g}, Bonferroni over {m} temperatures){also}",
        )
    return rows


@dataclass
class SeriesState:
    """The rubber at one temperature from a series: parameters, their covariance (α0, n, ln kw) and notes."""

    temperature: float  # [K]
    params: Any  # ParameterSet
    covariance: Any  # ParameterCovariance | None
    notes: list[str]


def series_at(series: dict[str, Any], temperature: float, *, extrapolate: bool = False, alpha0: float | None = None):
    """Return the :class:`SeriesState` at T [K] from report.json's ``"temperature_series"`` (delta method).

    α0(T) is interpolated piecewise-linearly between the measured temperatures and never extrapolated:
    outside them it must be given (``alpha0``).  ⟨k·w⟩(T) = ⟨k·w⟩_ref·a_T(T)ⁿ (Eqs 6-7 with WLF).

    Raises
    ------
    InputError
        T outside the measured temperatures without ``extrapolate``, or there without ``alpha0``; a report
        without a usable series.
    """
    from reboundfit.fitting.prediction import ParameterCovariance

    try:
        temps = np.array(series["temperatures_c"], dtype=float) + ZERO_CELSIUS
        cov_d = series["covariance"]
        phi = np.array(cov_d["values"], dtype=float)
        cov = np.array(cov_d["matrix"], dtype=float)
        t_ref = float(series["parameters"]["t_ref_c"]["value"]) + ZERO_CELSIUS
    except (KeyError, TypeError, ValueError):
        raise InputError("the report has no usable temperature_series (rebound fit --temperature-series)") from None
    m = len(temps)
    notes: list[str] = []
    inside = temps[0] <= temperature <= temps[-1]
    t_c = temperature - ZERO_CELSIUS
    span = f"{temps[0] - ZERO_CELSIUS:g} to {temps[-1] - ZERO_CELSIUS:g} °C"
    if not inside and not extrapolate:
        raise InputError(f"T = {t_c:g} °C is outside the measured temperatures ({span}): give --extrapolate to force")
    g = np.zeros((3, m + 4))
    if inside:
        j = min(int(np.searchsorted(temps, temperature, side="right")) - 1, m - 2)
        w = (temperature - temps[j]) / (temps[j + 1] - temps[j])
        g[0, j], g[0, j + 1] = 1 - w, w
        a0 = float(g[0] @ phi)
    elif alpha0 is None:
        raise InputError(f"T = {t_c:g} °C is outside {span}: α0(T) is not extrapolated; give it (--alpha0)")
    if alpha0 is not None:
        a0, g[0] = float(alpha0), 0.0
        notes.append(f"α0 = {a0:g} is given, not the series' (held: no uncertainty carried)")
    if not inside:
        notes.append(f"T = {t_c:g} °C is outside the measured temperatures ({span}): the WLF shift is extrapolated")
    n, lnkw, c1, c2 = phi[m : m + 4]
    x = temperature - t_ref
    lg = float(log10_shift(temperature, t_ref, c1, c2))
    g[1, m] = 1.0
    g[2, m], g[2, m + 1] = LN10 * lg, 1.0
    g[2, m + 2], g[2, m + 3] = n * LN10 * (-x / (c2 + x)), n * LN10 * c1 * x / (c2 + x) ** 2
    c3 = g @ cov @ g.T
    keep = [0, 1, 2] if alpha0 is None else [1, 2]
    pc: ParameterCovariance | None = ParameterCovariance(
        tuple(("alpha0", "n", "kw")[i] for i in keep), c3[np.ix_(keep, keep)]
    )
    if not np.all(np.isfinite(c3)):
        pc = None
        notes.append("the series' covariance is not finite: no interval")
    p = PAPER.with_(
        young_modulus=float(series["young_modulus"]), poisson=float(series["poisson"]), k=float(series["k"]),
        alpha0=a0, n=float(n), kw=math.exp(lnkw + n * LN10 * lg), name=f"temperature series at {t_c:g} °C",
    )  # fmt: skip
    return SeriesState(temperature, p, pc, notes)
