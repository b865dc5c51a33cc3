"""report.html (rendered in headless Chromium), summary.html, parameters.tex and FitResult.uvars.

The Chromium tests skip only when Debian's ``chromium`` is not installed (``.ci/run`` installs it).
"""

from __future__ import annotations

import base64
import json
import math
import re
import shutil
import struct
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from reboundfit.equations.heights import log_critical_height
from reboundfit.equations.model import indenter_critical_height
from reboundfit.report.format import fmt_g, format_pm
from reboundfit.report.html import esc, page, render_summary_html
from reboundfit.report.json_report import JOINT_NAMES
from reboundfit.report.tables import PARAMETERS_TEX, parameters_tex
from reboundfit.run.fit import run_fit

SAMPLE = sorted((Path(__file__).resolve().parents[1] / "sample_data" / "synthetic_paper_campaign").glob("*.csv"))
CHROMIUM = shutil.which("chromium")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (apt-get install -y chromium; .ci/run installs it)"
)
SECTIONS = ("parameters", "joint", "indenters", "figures", "warnings", "conditions", "provenance")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "rep"
    result = run_fit(SAMPLE, out)
    return result, out, json.loads((out / "report.json").read_text(encoding="utf-8"))


class Tags(HTMLParser):
    """Every start tag with its attributes, and the text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def parse(text: str) -> Tags:
    p = Tags()
    p.feed(text)
    return p


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", "not a PNG"
    return struct.unpack(">II", data[16:24])


def external_references(text: str) -> list[str]:
    """Every src/href that is neither a data: URI nor a fragment, and any url(...) or @import in a style."""
    bad = []
    for tag, attrs in parse(text).tags:
        for key in ("src", "href", "srcset", "data", "poster"):
            v = attrs.get(key)
            if v is not None and not (v.startswith("data:") or (key == "href" and v.startswith("#"))):
                bad.append(f"<{tag} {key}={v[:60]}>")
        if tag in ("script", "link", "iframe", "object", "embed", "base"):
            bad.append(f"<{tag}>")
    bad += re.findall(r"url\(|@import", "".join(re.findall(r"<style>(.*?)</style>", text, re.S)))
    return bad


def test_external_reference_check_catches_what_it_must():
    page = (
        '<img src="https://x.org/a.png"><a href="file:///etc/passwd">x</a><link href="s.css"><style>@import x</style>'
    )
    assert len(external_references(page)) == 5
    assert external_references('<img src="data:image/png;base64,AA"><a href="#p">p</a>') == []


def test_report_html_is_self_contained_and_complete(report):
    result, out, rep = report
    text = (out / "report.html").read_text(encoding="utf-8")
    assert external_references(text) == []
    tags = parse(text)
    ids = {a.get("id") for _, a in tags.tags}
    assert set(SECTIONS) <= ids
    imgs = {a["data-figure"]: a["src"] for t, a in tags.tags if t == "img"}
    assert set(imgs) == set(result.figure_files) and len(imgs) == 6
    for name, src in imgs.items():  # each figure inline, the very PNG written to figures/
        data = base64.b64decode(src.split(",", 1)[1])
        assert data == (out / result.figure_files[name][0]).read_bytes()
        assert min(png_size(data)) > 100
    body = " ".join(tags.text)
    for name in JOINT_NAMES:  # the parameter table: values ± stderr and the 95 % interval, as report.md has them
        b = rep[name]
        assert format_pm(b["value"], b["stderr"]) in body
        assert f"[{fmt_g(b['ci_low'])}, {fmt_g(b['ci_high'])}]" in body
    for w in rep["warnings"]:
        assert esc(w["code"]) in text and esc(w["message"]) in text
    for row in rep["indenters"]:
        assert row["indenter"] in body
    em = rep["error_model"]
    assert fmt_g(em["sigma_abs_m"]["value"] * 1e3, 3) in body and fmt_g(em["sigma_rel"]["value"] * 100, 3) in body
    for key in rep["config"]:
        if key != "parameters":
            assert key in body
    for inp in rep["provenance"]["inputs"]:
        assert inp["sha256"] in body
    assert '<meta name="viewport"' in text and "@media print" in text and "size: A4" in text
    assert "J m<sup>-(2+n)</sup> s<sup>n</sup></span>" in text


def test_summary_html_holds_the_table_and_the_figure(report, tmp_path):
    _result, out, _rep = report
    figure = next(out.glob("figures/*.png"))
    rows = [
        {"sample": "A<&>", "alpha0": 0.62, "alpha0_stderr": 0.002, "n": 0.55, "n_stderr": 0.004, "kw": 35.0}
        | {"kw_stderr": 0.14, "w": 0.0243, "w_stderr": 1e-4, "beta": 0.565, "psi": -2.3, "warnings": 3, "error": None},
        dict.fromkeys(["alpha0", "n", "kw", "w", "beta", "psi"]) | {"sample": "B", "error": "no CSV", "warnings": None},
    ]
    text = render_summary_html(rows, figure)
    assert external_references(text) == []
    assert "A&lt;&amp;&gt;" in text and "<A<&>" not in text and format_pm(0.62, 0.002) in text and "no CSV" in text
    imgs = [a for t, a in parse(text).tags if t == "img"]
    assert len(imgs) == 1 and base64.b64decode(imgs[0]["src"].split(",", 1)[1]) == figure.read_bytes()


def chromium(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run", "--disable-extensions", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)


def load_problems(stderr: str) -> list[str]:
    """Console messages (a blocked or failed load, a CSP violation, a script error) and network errors."""
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln or "net::ERR" in ln or "Failed to load" in ln]


@needs_chromium
def test_chromium_renders_it_loading_nothing_and_prints_on_a4(report, tmp_path):
    _result, out, _rep = report
    shot, pdf = tmp_path / "shot.png", tmp_path / "report.pdf"
    run = chromium(
        f"--screenshot={shot}",
        f"--print-to-pdf={pdf}",
        "--no-pdf-header-footer",
        "--window-size=1280,2000",
        "--enable-logging=stderr",
        "--v=0",
        (out / "report.html").as_uri(),
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert load_problems(run.stderr) == []
    assert png_size(shot.read_bytes()) == (1280, 2000)
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    assert pixels.std() > 0.05  # not blank: text, tables and figures
    assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 200  # the figures' colours
    boxes = re.findall(rb"/MediaBox \[\s*0 0 ([0-9.]+) ([0-9.]+)\s*\]", pdf.read_bytes())
    assert len(boxes) >= 2  # several A4 pages
    for w, h in boxes:
        assert abs(float(w) - 595.28) < 1.5 and abs(float(h) - 841.89) < 1.5  # A4 in points

    # The check sees a page that loads from outside (the same flags, a page that breaks the rule).
    bad = tmp_path / "bad.html"
    bad.write_text(page("bad", ['<p>x</p><img src="https://example.org/x.png">']), encoding="utf-8")  # same head
    run = chromium(f"--screenshot={tmp_path / 'bad.png'}", "--enable-logging=stderr", "--v=0", bad.as_uri())
    assert any("example.org" in ln for ln in load_problems(run.stderr))


PROBE = """<script>
window.addEventListener("load", function () {
  var imgs = Array.from(document.images).map(function (i) {
    return [i.dataset.figure, i.naturalWidth, i.naturalHeight, i.getBoundingClientRect().width]; });
  var wide = Array.from(document.querySelectorAll("main *")).filter(function (e) {
    return e.getBoundingClientRect().right > window.innerWidth + 1 && !e.closest(".scroll"); })
    .map(function (e) { return e.tagName; });
  var p = document.createElement("pre"); p.id = "probe";
  p.textContent = JSON.stringify({inner: window.innerWidth, scroll: document.documentElement.scrollWidth,
    imgs: imgs, wide: wide, scrollers: document.querySelectorAll(".scroll table").length});
  var host = window.parent !== window ? window.parent.document : document;  // framed at a phone's width
  host.body.appendChild(host.importNode(p, true));
});
</script>"""
#: The page in a frame 390 px wide (a phone's CSS width; a headless window is at least 500 px wide).
FRAME = (
    '<!DOCTYPE html><html><body style="margin:0">'
    '<iframe src="probe.html" width="390" height="844"></iframe></body></html>'
)


@needs_chromium
def test_on_a_phone_every_figure_loads_and_nothing_overflows(report, tmp_path):
    """The page at a phone's width (390 CSS px, in a frame): measured in the page by a probe script (on a
    copy without the CSP, which would block it)."""
    result, out, _rep = report
    text = (out / "report.html").read_text(encoding="utf-8")
    probe = tmp_path / "probe.html"
    probe.write_text(
        re.sub(r'<meta http-equiv="Content-Security-Policy"[^>]*>', "", text).replace("</body>", PROBE + "</body>")
    )
    (tmp_path / "frame.html").write_text(FRAME)
    run = chromium(
        "--allow-file-access-from-files", "--window-size=800,900", "--dump-dom", (tmp_path / "frame.html").as_uri()
    )
    m = re.search(r'<pre id="probe">(.*?)</pre>', run.stdout)
    assert m, run.stderr[-2000:]
    got = json.loads(m.group(1).replace("&quot;", '"'))
    assert got["inner"] == 390 and got["scroll"] <= got["inner"], got  # no sideways scrolling of the page
    assert got["wide"] == [], got  # only the tables' own boxes scroll sideways
    assert got["scrollers"] >= 3
    names = {name for name, *_ in got["imgs"]}
    assert names == set(result.figure_files)
    for name, w, h, shown in got["imgs"]:
        assert w > 100 and h > 100, name  # decoded: it loaded
        assert shown <= got["inner"], name  # shrunk to the width


# --- parameters.tex --------------------------------------------------------------------------------------


def test_parameters_tex_is_a_booktabs_table_rounded_as_report_md(report):
    result, out, rep = report
    tex = (out / PARAMETERS_TEX).read_text(encoding="utf-8")
    assert tex == parameters_tex(result)
    body = tex[tex.index(r"\begin{tabular}{llll}") : tex.index(r"\end{tabular}")]
    assert body.count(r"\toprule") == body.count(r"\midrule") == body.count(r"\bottomrule") == 1
    rows = [ln for ln in body.splitlines() if ln.startswith("$")]
    assert len(rows) == len(JOINT_NAMES)  # α0, n, ⟨k·w⟩, w, β, ψ, R, e0
    for name, row in zip(JOINT_NAMES, rows, strict=True):
        b = rep[name]
        cells = [c.strip() for c in row.removesuffix("\\\\").split("&")]
        assert len(cells) == 4
        assert cells[2] == "$" + format_pm(b["value"], b["stderr"]).replace("±", r"\pm") + "$"
        assert cells[3] == f"$[{fmt_g(b['ci_low'])}, {fmt_g(b['ci_high'])}]$"
    assert r"J\,m$^{-(2+n)}$\,s$^{n}$" in tex and r"$\langle k\,w\rangle$" in tex and r"$\alpha_0$" in tex
    assert "---" not in body  # everything estimated on the sample
    assert body.count("{") == body.count("}")


def test_parameters_tex_marks_null_and_held_values(report):
    result, _out, _rep = report
    from dataclasses import replace

    from reboundfit.fitting.result import JointParameter

    joint = result.joint
    params = dict(joint.parameters)
    params["psi"] = JointParameter(None, None, None, None, "1")
    params["n"] = JointParameter(0.55, None, None, None, "1")
    held = replace(result, joint=replace(joint, parameters=params, fixed={"n": 0.55}))
    tex = parameters_tex(held)
    rows = {ln.split("&")[0].strip(): ln for ln in tex.splitlines() if ln.startswith("$")}
    assert r"---\textsuperscript{a}" in rows[r"$\psi$"]
    assert r"$0.5500$\textsuperscript{b}" in rows["$n$"] or r"$0.55$\textsuperscript{b}" in rows["$n$"]
    assert r"\textsuperscript{a}not determined by the data" in tex and r"\textsuperscript{b}held" in tex
    none = parameters_tex(replace(result, joint=None, joint_error="joint fit: 100% of h_c & more"))
    assert none.count(r"---\textsuperscript{a}") == len(JOINT_NAMES) and r"100\% of h\_c \& more" in none


# --- uvars -----------------------------------------------------------------------------------------------


def test_uvars_carry_the_covariance_as_the_delta_method(report):
    result, _out, rep = report
    u = result.uvars
    assert set(u) == {"alpha0", "n", "kw"}
    joint = result.joint
    C = np.asarray(joint.covariance)  # over θ = (α0, n, ln⟨k·w⟩)
    a0, n, kw, k = joint.value("alpha0"), joint.value("n"), joint.value("kw"), result.k
    for name in ("alpha0", "n", "kw", "w", "beta", "psi"):  # the report's stderr, where it is defined
        assert rep[name]["stderr"] == pytest.approx(
            {"w": (u["kw"] / k), "beta": (4 + 3 * u["n"]) / 10, "psi": -10 / (6 - 3 * u["n"])}.get(
                name, u.get(name)
            ).std_dev,
            rel=1e-9,
        )
    # w = kw / k: var = kw² C22 / k²
    assert (u["kw"] / k).std_dev == pytest.approx(kw * math.sqrt(C[2, 2]) / k, rel=1e-12)
    # β = (4 + 3n)/10 (Eq 26)
    assert ((4 + 3 * u["n"]) / 10).std_dev == pytest.approx(0.3 * math.sqrt(C[1, 1]), rel=1e-12)
    # h_c of ball 3 (Eq 17) in log space, by the user's own expression of the uncertainties values
    from uncertainties import umath

    ind = result.campaign.indenters["ball3"]
    pset = result.joint_parameter_set()
    K = pset.elastic_constant

    def ln_hc(a0_, n_, lkw):
        return log_critical_height(
            mass=ind.mass, radius=ind.radius, elastic_constant=K, alpha0=a0_, n=n_, kw=math.exp(lkw)
        )

    theta = np.array([a0, n, math.log(kw)])
    grad = np.array(
        [(ln_hc(*(theta + e)) - ln_hc(*(theta - e))) / (2 * e[j]) for j, e in enumerate(np.diag([1e-6, 1e-6, 1e-6]))]
    )
    hc = indenter_critical_height(ind, pset)
    delta = hc * math.sqrt(grad @ C @ grad)  # σ(h_c) = h_c σ(ln h_c)
    g = 9.80665
    from reboundfit.units import HERTZ_CONSTANT_PAPER as c

    un = u["n"]
    la = (
        un * (math.log(2.0 / c) + 0.2 * math.log(225.0 / 256.0))
        + (2.0 - un) / 5.0 * math.log(2.5)
        + (4.0 + 3.0 * un) / 5.0 * math.log(ind.radius)
        + un / 2.0 * math.log(2.0 * g)
        + math.log(math.pi)
        + umath.log(u["kw"])
    )
    lb = (
        (3.0 + un) / 5.0 * math.log(ind.mass * g)
        + (2.0 - un) / 5.0 * math.log(K)
        + (8.0 - un) / 10.0 * umath.log(u["alpha0"])
    )
    user_hc = umath.exp(10.0 / (6.0 - 3.0 * un) * (la - lb))
    assert user_hc.nominal_value == pytest.approx(hc, rel=1e-9)
    assert user_hc.std_dev == pytest.approx(delta, rel=1e-5)
    assert user_hc.std_dev == pytest.approx(joint.indenter("ball3").critical_height_fitted_stderr_m, rel=1e-3)


def test_uvars_leave_out_what_was_not_estimated(report):
    result, _out, _rep = report
    from dataclasses import replace

    from reboundfit.fitting.result import JointParameter

    joint = result.joint
    params = dict(joint.parameters) | {"n": JointParameter(0.55, None, None, None, "1")}
    cov = np.array(joint.covariance, dtype=float)
    cov[1, :] = cov[:, 1] = np.nan
    held = replace(
        result, joint=replace(joint, parameters=params, fitted=["alpha0", "kw"], fixed={"n": 0.55}, covariance=cov)
    )
    u = held.uvars
    assert set(u) == {"alpha0", "kw"}
    assert u["kw"].std_dev == pytest.approx(result.uvars["kw"].std_dev, rel=1e-12)
    assert replace(result, joint=None).uvars == {}
    assert replace(result, joint=replace(joint, success=False)).uvars == {}


def test_user_text_shows_literally(report):
    result, out, rep = report
    import copy

    from reboundfit.report.html import render_html

    hostile = copy.deepcopy(rep)
    hostile["indenters"][0]["indenter"] = '<script>alert("x")</script>'
    hostile["warnings"].append({"code": "input_note", "message": '<img src="https://x.org/a.png"> & "quotes"'})
    text = render_html(result, out, hostile)
    assert external_references(text) == []
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in text
    assert "&lt;img src=&quot;https://x.org/a.png&quot;&gt; &amp; &quot;quotes&quot;" in text
