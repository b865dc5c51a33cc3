"""Writing the ``rebound fit`` reports.

``report.json`` (:mod:`~reboundfit.report.json_report`), ``report.md`` (:mod:`~reboundfit.report.markdown`),
``report.html`` (:mod:`~reboundfit.report.html`), the tables ``parameters.csv``, ``parameters.tex`` and
``indenters.csv`` (:mod:`~reboundfit.report.tables`), and on request ``report.ipynb`` with its ``fit.toml``
(:func:`write_notebook`).  The terminal summary is in :mod:`~reboundfit.report.terminal` (``format_summary`` is imported
here for the CLI).

``report.ipynb`` (``rebound fit … --notebook``) rebuilds the report from its inputs: it re-reads the same
CSV files (by their path relative to the report folder, else the absolute path of the run; each checked
against the sha256 of the report's provenance), refits through the public API (:func:`reboundfit.fit`)
with the run's settings (``fit.toml`` beside it, ``FitSettings.to_toml`` read back by
``FitSettings.read``), shows every number (the parameters, the per-indenter table, the fit statistics and
error model, the warnings, the correlated ``FitResult.uvars``) and every figure, compares its numbers
with ``report.json`` and states the versions then and now.  It is written as plain nbformat-4 JSON
(nothing beyond the standard library); running it needs Jupyter (or ``nbclient``) and an IPython kernel.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

from reboundfit.diagnostics import InputError
from reboundfit.fitting.result import FitResult
from reboundfit.provenance import version
from reboundfit.report.html import REPORT_HTML, render_html
from reboundfit.report.json_report import RESIDUALS_FILE, report_dict, write_residuals
from reboundfit.report.markdown import render_markdown
from reboundfit.report.tables import write_parameters_tex, write_tables
from reboundfit.report.terminal import format_summary

__all__ = ["format_summary", "notebook_inputs", "write_notebook", "write_reports"]


def write_reports(
    result: FitResult, folder: Path, *, notebook: bool = False, final: Path | None = None
) -> dict[str, Path]:
    """Write the report documents and tables into ``folder``.

    They are ``report.json``, ``report.md``, ``report.html``, ``parameters.csv``, ``parameters.tex``,
    ``indenters.csv``, (with a joint fit) ``residuals.csv`` and (``notebook``) ``report.ipynb`` and ``fit.toml``.
    The folder's ``figures/`` are already written (``final``: the folder it will be moved to, which the notebook names).

    Returns their paths by key (``json``, ``md``, ``html``, ``parameters``, ``tex``, ``indenters``,
    ``residuals``, ``notebook``, ``settings``).
    """
    rep = report_dict(result)
    folder = Path(folder)
    paths = write_tables(result, folder)
    pj = folder / "report.json"
    pj.write_text(json.dumps(rep, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    pm = folder / "report.md"
    pm.write_text(render_markdown(result, rep), encoding="utf-8")
    ph = folder / REPORT_HTML
    ph.write_text(render_html(result, folder, rep), encoding="utf-8")
    paths = {"json": pj, "md": pm, "html": ph, **paths, "tex": write_parameters_tex(result, folder)}
    if notebook:
        paths.update(write_notebook(result, folder, final))
    if result.joint is not None:
        paths["residuals"] = folder / RESIDUALS_FILE
        write_residuals(result.joint, paths["residuals"])
    return paths


#: File names in a report folder.
NOTEBOOK_FILE = "report.ipynb"
SETTINGS_FILE = "fit.toml"


def notebook_inputs(result: FitResult) -> list[str]:
    """Return the inputs of ``result`` as files the notebook can read again.

    Raises
    ------
    InputError
        If an input is standard input (``-``) or a DataFrame: the notebook could not read it again.
    """
    bad = [f for f in result.files if f == "-" or f.startswith("<") or not Path(f).is_file()]
    if bad or not result.files:
        raise InputError(
            f"report.ipynb (--notebook) needs the inputs as files it can read again; "
            f"{bad[0] if bad else 'no input'} is not one (save it to a CSV file and fit that)"
        )
    return list(result.files)


def _cell(kind: str, source: str, k: int, tags: Sequence[str] = ()) -> dict[str, object]:
    cell: dict[str, object] = {
        "cell_type": kind,
        "id": f"cell-{k}",
        "metadata": {"tags": list(tags)} if tags else {},
        "source": source.strip("\n").splitlines(keepends=True),
    }
    if kind == "code":
        cell |= {"execution_count": None, "outputs": []}
    return cell


#: The notebook's cells after the inputs: refit through the public API, show every number and figure,
#: compare with report.json. None holds anything of the run: those cells come first (:func:`notebook_json`).
_REFIT_CELLS: tuple[tuple[str, str], ...] = (
    (
        "code",
        """settings = FitSettings.read(HERE / "fit.toml")  # the run's settings
print(settings.to_toml())
result = reboundfit.fit(files, settings=settings)
result""",
    ),
    (
        "code",
        """from reboundfit.report.format import fmt_g, format_pm

print(result.method)
for name, row in result.parameters.iterrows():
    interval = "—" if row.ci_low != row.ci_low else f"[{fmt_g(row.ci_low)}, {fmt_g(row.ci_high)}]"  # NaN: none
    print(f"{name:12} = {format_pm(row.value, row.stderr):>22}  95 % {interval:>22}  {row.unit}")
result.parameters""",
    ),
    ("code", "result.indenters"),
    (
        "code",
        """from reboundfit.report.markdown import error_model_text

if result.joint is not None:
    print(result.fit_report(min_correl=0.1))
    print()
    print(error_model_text(result.joint.error_model).replace("**", ""))
for w in result.to_dict()["warnings"]:
    print(f"[{w['code']}] {w['message']}")""",
    ),
    (
        "code",
        """# Correlated values (the `uncertainties` package): any expression of them carries the covariance.
u = result.uvars
print(u)
if "kw" in u:
    print("w = kw / k =", u["kw"] / result.k, "J m^-2")
if "n" in u:
    print("beta = (4 + 3n)/10 =", (4 + 3 * u["n"]) / 10)""",
    ),
    (
        "code",
        """import io

from IPython.display import Image, Markdown, display

from reboundfit.report.format import FIGURE_CAPTIONS, MODEL_FIGURE_CAPTIONS

# Each figure is a matplotlib Figure: restyle it, or save it in any format (fig.savefig("x.pdf")).
for name, fig in result.figures().items():
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    caption = FIGURE_CAPTIONS.get(name) or MODEL_FIGURE_CAPTIONS.get(name, "")
    display(Markdown(f"**{name}**: {caption}"), Image(buf.getvalue()))""",
    ),
    (
        "code",
        """# The numbers again, compared with report.json (equal: the same inputs, settings and versions).
from IPython.display import JSON

new = result.to_dict()
KEYS = ("value", "stderr", "ci_low", "ci_high")
PARAMETERS = ("alpha0", "n", "kw", "w", "beta", "psi", "resilience_percent", "restitution", "n_from_psi", "n_from_beta")
numbers = {name: {k: (new.get(name) or {}).get(k) for k in KEYS} for name in PARAMETERS}
numbers["critical_height_m"] = {r["indenter"]: r["critical_height_m"] for r in new["indenters"]}
numbers["procedure"] = new["procedure"]
for key in ("chi2", "aic", "bic", "ndata"):
    numbers[key] = (new["joint_fit"] or {}).get(key)
differ = [n for n in PARAMETERS if numbers[n] != {k: (REPORT.get(n) or {}).get(k) for k in KEYS}]
differ += [] if numbers["procedure"] == REPORT["procedure"] else ["procedure"]
print("every parameter equals report.json's" if not differ else f"differs from report.json: {differ}")
display(JSON(numbers))""",
    ),
)


def notebook_json(result: FitResult, final: Path) -> dict[str, object]:
    """Return the notebook (nbformat 4.5) that rebuilds the report that will live in the folder ``final``."""
    final = Path(final).resolve()
    sha = {i["path"]: i.get("sha256") for i in (result.provenance or {}).get("inputs") or []}
    inputs = []
    for f in notebook_inputs(result):
        absolute = Path(f).resolve()
        inputs.append((Path(os.path.relpath(absolute, final)).as_posix(), str(absolute), sha.get(f)))
    cmd = " ".join((result.provenance or {}).get("command") or [])
    listing = "\n".join(f"    ({rel!r}, {absolute!r}, {digest!r})," for rel, absolute, digest in inputs)
    cells = [
        (
            "markdown",
            f"""# Rebuilding this rebound report

Written by reboundfit {version()} beside `report.json` (`{cmd.replace("`", "'")}`). Run all cells: they read the
same CSV files again, fit them with the same settings (`fit.toml`) through the public API (`reboundfit.fit`),
show every number and figure of the report, and compare the numbers with `report.json`.""",
        ),
        (
            "code",
            f"""import hashlib
import json
from pathlib import Path

import reboundfit
from reboundfit.provenance import versions
from reboundfit.settings import FitSettings

# Jupyter runs a notebook in its own folder, the report folder; else the folder the report was written to.
HERE = Path.cwd() if (Path.cwd() / "report.json").is_file() else Path({str(final)!r})
REPORT = json.loads((HERE / "report.json").read_text(encoding="utf-8"))
then, now = REPORT["provenance"]["versions"], versions()
print(f"{{'package':12}} {{'now':>12}} {{'report':>12}}")
for name in sorted(set(then) | set(now)):
    print(f"{{name:12}} {{now.get(name)!s:>12}} {{then.get(name)!s:>12}}")""",
        ),
        (
            "code",
            f"""# The inputs: (relative to the report folder, absolute when it was written, sha256 then)
INPUTS = [
{listing}
]
files = []
for rel, absolute, digest in INPUTS:
    path = (HERE / rel).resolve() if (HERE / rel).is_file() else Path(absolute)
    same = digest is None or hashlib.sha256(path.read_bytes()).hexdigest() == digest
    print(path, "(the file the report read)" if same else "(CHANGED since the report: sha256 differs)")
    files.append(str(path))""",
        ),
        *_REFIT_CELLS,
    ]
    tags = {len(cells) - 1: ["numbers"]}
    return {
        "cells": [_cell(kind, src, k, tags.get(k, ())) for k, (kind, src) in enumerate(cells)],
        "metadata": {
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python"},
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }


def write_notebook(result: FitResult, folder: Path, final: Path | None = None) -> dict[str, Path]:
    """Write ``report.ipynb`` and its ``fit.toml`` (``result.settings.to_toml()``) into ``folder``.

    ``final`` is the folder the report will be moved to (the notebook's fallback for its own folder);
    default ``folder``.  Returns their paths (``notebook``, ``settings``).

    Raises
    ------
    InputError
        If an input cannot be read again (:func:`notebook_inputs`).
    """
    folder = Path(folder)
    nb = notebook_json(result, final or folder)
    settings = folder / SETTINGS_FILE
    settings.write_text(result.settings.to_toml(), encoding="utf-8")
    path = folder / NOTEBOOK_FILE
    path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return {"notebook": path, "settings": settings}
