"""Probe of the outlier screen on correct-model campaigns: what σ it used, and what z it flagged.

Wraps ``joint._screen_outliers`` to record, per campaign, the screen's residuals, its threshold, where σ
came from and which σ the screen's t fit estimated, plus the residuals of a t fit with both σ free.

    python benchmarks/outlier_probe.py KIND --seeds 200 [--start 0] [--out FILE.pkl]

KIND is a kind of ``benchmarks/false_alarms.py`` (``simulated_paper``, ``paper_rubber_control``,
``null:4_alpha0_rising``, ...) or ``cell:NAME``, a cell of ``benchmarks/coverage.py`` (``cell:3x5``), fitted
like those kinds (joint fit, covariance intervals).  Prints each flagged campaign's three largest |r|,
the σ used (main fit, screen's t fit) and which σ the t fit estimated, then the count.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

import false_alarms  # noqa: E402

from reboundfit.campaign.read import as_sources, read_campaign  # noqa: E402
from reboundfit.fitting import joint  # noqa: E402

RECORD: dict = {}


def _hooked(orig):
    def screen(campaign, prob, sol, theta, vary, bounds, nu, log, refit_options):
        ee = sol.errors
        free = joint.st_free(sol)
        st = joint.fit_student_t(
            prob,
            theta,
            vary,
            bounds[0],
            bounds[1],
            ee.errors,
            free,
            joint.SCREEN_NU,
            dof_factor=ee.dof_factor,
            tol=joint.SCREEN_TOL,
        )
        stf = joint.fit_student_t(
            prob,
            theta,
            vary,
            bounds[0],
            bounds[1],
            ee.errors,
            (True, True),
            joint.SCREEN_NU,
            dof_factor=ee.dof_factor,
            tol=joint.SCREEN_TOL,
        )
        RECORD.update(
            source=ee.source,
            kind=ee.kind,
            free=free,
            at_floor=tuple(ee.at_floor),
            sig=(ee.errors.rebound_abs, ee.errors.rebound_rel),
            rep_dof=ee.replicate_dof,
            p=int(np.sum(vary)),
            z_gauss=joint.rebound_z(prob, theta),
            z_t=joint.rebound_z(st.plain, st.theta),
            sig_t=(st.errors.rebound_abs, st.errors.rebound_rel),
            z_tfree=joint.rebound_z(stf.plain, stf.theta),
            sig_tfree=(stf.errors.rebound_abs, stf.errors.rebound_rel),
            y=np.concatenate([prob.talc_y, prob.bounce_y]),
        )
        out = orig(campaign, prob, sol, theta, vary, bounds, nu, log, refit_options)
        RECORD["flagged"] = out is not None
        RECORD["thr"] = None if out is None else out["threshold"]
        return out

    return screen


def _campaign(kind: str, seed: int) -> tuple:
    """The campaign of ``kind`` at ``seed`` and its fit options (E, Poisson's ratio)."""
    if kind.startswith("cell:"):
        import coverage

        c, truth = coverage.cell_design(kind[5:])(seed)
        return c, {"young_modulus": truth.young_modulus, "poisson": truth.poisson, "k": truth.k}
    cmp = false_alarms.kinds()[kind](seed)
    frames = [cmp.drops] + ([cmp.critical] if cmp.critical is not None else [])
    c = read_campaign(as_sources(frames, cmp.case), warnings=[])
    return c, {k: v for k, v in cmp.fit_options.items() if k in ("young_modulus", "poisson")}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("kind")
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    joint._screen_outliers = _hooked(joint._screen_outliers)
    rows = []
    for seed in range(args.start, args.start + args.seeds):
        c, opts = _campaign(args.kind, seed)
        RECORD.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = joint.fit_joint(c, intervals="covariance", **opts)
        rec = dict(RECORD, seed=seed, codes=[w.code for w in fit.warnings])
        rows.append(rec)
        if rec.get("flagged"):
            z = rec["z_t"] * joint.gaussian_scale_ratio(joint.SCREEN_NU)
            i = np.argsort(-np.abs(z))[:3]
            sg, st, sf = (f"{x[0] * 1e3:.3g} mm/{x[1]:.3g}" for x in (rec["sig"], rec["sig_t"], rec["sig_tfree"]))
            print(
                f"seed {seed}: N={z.size} sigma from {rec['source']} ({rec['rep_dof']} dof): {sg}; "
                f"screen's t fit estimates {rec['free']}: {st} (both free: {sf}); thr={rec['thr']:.2f}; "
                f"largest r={np.round(z[i], 2)} (Gaussian fit's {np.round(rec['z_gauss'][i], 2)}) "
                f"at h'={np.round(rec['y'][i] * 1e3, 1)} mm",
                flush=True,
            )
    k = sum(bool(r.get("flagged")) for r in rows)
    print(f"{args.kind}: flagged {k}/{len(rows)}")
    if args.out:
        with open(args.out, "wb") as fh:
            pickle.dump(rows, fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
