"""Evidence reports (afsmc.report): every number of the page is the files' number, the page
loads nothing from anywhere, it renders in a real browser, requirements get their verdicts,
and the design checks compute what their equations say."""
from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from afsmc.analysis.evidence import boundary_layer, reaching_check
from afsmc.analysis.paper_setup import READINGS
from afsmc.campaign import load
from afsmc.cli import main
from afsmc.design import SMCDesign
from afsmc.errors import InputError
from afsmc.report import write_report
from afsmc.report.document import shown
from afsmc.report.requirements import parse_requirements

from test_campaign import BASE, CAMPAIGN, SENSOR_FACTOR
from test_compare import SHORT

REPO = Path(__file__).resolve().parents[1]
REQUIREMENTS = """
[requirements]
failure_pct = 0.0
overshoot_pct = 10.0
IAE = { max = 1000.0, statistic = "median" }
"""


class Cells(HTMLParser):
    """The table cells of a page: (data-ref, data-value, text) and every URL-like attribute."""

    def __init__(self):
        super().__init__()
        self.cells, self.urls, self.tags = [], [], set()
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        for key in ("src", "href", "data", "action", "poster"):
            if key in a:
                self.urls.append(a[key])
        if tag == "td":
            self._cell = [a.get("data-ref"), a.get("data-value"), a.get("class"), ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[3] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.cells.append(tuple(self._cell))
            self._cell = None


def _parse(path: Path) -> Cells:
    p = Cells()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def _walk(doc, keys):
    for k in keys:
        if k == "worst-step":                 # a metric per depth step: its largest step
            return None if any(v is None for v in doc) else max(doc)
        doc = doc[int(k)] if isinstance(doc, list) else doc[k]
    return doc


def _file_value(folder: Path, ref: str):
    """The number ``ref`` ("file:key/key") names, read from the folder's files here, by
    means independent of the report's code."""
    source, _, key = ref.partition(":")
    keys = key.split("/")
    if source.endswith(".json"):
        return _walk(json.loads((folder / source).read_text()), keys)
    if source == "summary.csv":
        import csv
        rows = list(csv.DictReader((folder / source).open()))
        if "statistic" in rows[0]:                     # a campaign's summary
            c, stat, metric, field = keys
            metric = "" if metric == "-" else metric
            row = next(r for r in rows if (r["controller"], r["statistic"], r["metric"]) ==
                       (c, stat, metric))
        else:                                          # a tuning's summary
            c, gains, ens, field = keys
            row = next(r for r in rows if (r["controller"], r["gains"], r["ensemble"]) ==
                       (c, gains, ens))
        return float(row[field]) if row[field] != "" else None
    if source == "paired.csv":
        import csv
        a, b, metric, field = keys
        row = next(r for r in csv.DictReader((folder / source).open())
                   if (r["a"], r["b"], r["metric"]) == (a, b, metric))
        return float(row[field]) if row[field] != "" else None
    if source == "chunks":
        c, case, metric = keys
        df = load(folder)
        v = df[(df["controller"] == c) & (df["case"] == int(case))][metric].iloc[0]
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)
    return "not a file"


def check_numbers(folder: Path, minimum: int) -> int:
    """Every cell with a data-ref equals its file's number (exactly) and shows it as the
    report's one formatter does (4 significant digits; integers in full); returns the count
    of cells checked."""
    checked = 0
    for ref, value, _, text in _parse(folder / "report.html").cells:
        if ref is None:
            continue
        expected = _file_value(folder, ref)
        if expected == "not a file":
            continue
        if expected is None:
            assert value is None and text == "n/a", ref
        else:
            assert value is not None and float(value) == float(expected), (ref, value,
                                                                           expected)
            assert text == shown(expected), (ref, text)
        checked += 1
    assert checked >= minimum, checked
    return checked


def check_self_contained(path: Path) -> None:
    """No external URL: every src/href is inline data or an anchor of the page; no
    script, link, @import or url() that could fetch anything."""
    html = path.read_text(encoding="utf-8")
    p = _parse(path)
    bad = [u for u in p.urls if not (u.startswith("data:") or u.startswith("#"))]
    assert not bad, bad
    assert not {"script", "link", "iframe", "object", "embed"} & p.tags
    assert not re.search(r"https?://|@import|url\(|//[a-z0-9.-]+\.[a-z]{2,}/", html, re.I)


@pytest.mark.parametrize("snippet", [
    '<img src="https://example.org/a.png">', '<link rel="stylesheet" href="s.css">',
    '<script src="x.js"></script>', '<p style="background: url(a.png)">x</p>',
    '<a href="http://example.org">x</a>', "<style>@import 'x.css';</style>"])
def test_the_self_containment_check_catches_each_kind_of_external_reference(tmp_path,
                                                                            snippet):
    page = tmp_path / "p.html"
    page.write_text(f"<html><body><table><tr><td>1</td></tr></table>{snippet}</body></html>")
    with pytest.raises(AssertionError):
        check_self_contained(page)


# -- folders ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "results"
    assert main(["paper", "--out", str(out)]) == 0
    return out


def _scenario_with_requirements(folder: Path) -> Path:
    text = (resources.files("afsmc") / "scenarios" / "paper_case2_afsmc_uncertain.toml"
            ).read_text()
    path = folder / "case2_req.toml"
    path.write_text(text + REQUIREMENTS)
    return path


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sim")
    assert main(["simulate", str(_scenario_with_requirements(tmp)), "--out",
                 str(tmp / "run")]) == 0
    assert main(["report", str(tmp / "run")]) == 0
    return tmp / "run"


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """test_compare's short noisy step on the nonlinear REMUS (kernels it compiles)."""
    tmp = tmp_path_factory.mktemp("cmp")
    path = tmp / "short_req.toml"
    path.write_text(SHORT + REQUIREMENTS)
    assert main(["compare", str(path), "--controllers", "afsmc,pid,lqi", "--out",
                 str(tmp / "cmp")]) == 0
    assert main(["report", str(tmp / "cmp")]) == 0
    return tmp / "cmp"


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("camp")
    (tmp / "base.toml").write_text(BASE)
    path = tmp / "c.toml"
    path.write_text(CAMPAIGN.format(chunk=7, design="monte_carlo", extra=SENSOR_FACTOR)
                    + REQUIREMENTS)
    assert main(["campaign", "run", str(path), "--out", str(tmp / "out"), "--quiet"]) == 0
    assert main(["report", str(tmp / "out")]) == 0
    return tmp / "out"


# -- every kind ------------------------------------------------------------------------
def test_paper_writes_its_report_by_default(paper):
    path = paper / "report.html"
    check_self_contained(path)
    n = check_numbers(paper, minimum=40)
    html = path.read_text()
    for tag, title, _ in READINGS:              # every reading, by tag, on the page
        assert f"<td>{tag}</td>" in html, tag
    assert "Table 3" in html and html.count("<img") == 6
    # Table 3's published values, as printed in the paper, are on the page by reference
    cells = {ref: shown for ref, _, _, shown in _parse(path).cells if ref}
    assert cells["table3.json:1/paper_E_z"] == "0.0201"
    assert cells["table3.json:2/paper_E_u"] == "0.0002095"
    assert n > 0


def test_paper_no_report(paper, tmp_path, monkeypatch):
    """--no-report: the paper's files without the page (their run replaced by the fixture's
    files, so the paper is not flown twice); afsmc report writes it afterwards."""
    import shutil as sh

    def copy_of_the_paper(out):
        for f in paper.iterdir():
            if f.name not in ("report.html", ".afsmc-output.json"):
                sh.copy(f, out / f.name)
        return [], [out / "table3.json"]

    monkeypatch.setattr("afsmc.analysis.paper_report.run_paper", copy_of_the_paper)
    assert main(["paper", "--out", str(tmp_path / "r"), "--no-report"]) == 0
    assert not (tmp_path / "r" / "report.html").exists()
    assert main(["report", str(tmp_path / "r")]) == 0            # written afterwards
    assert (tmp_path / "r" / "report.html").read_text().count("<img") == 6


def test_simulate_report(simulated):
    check_self_contained(simulated / "report.html")
    check_numbers(simulated, minimum=30)
    verdicts = {(shown.split(" <=")[0]): cls for ref, _, cls, shown in
                _rows(simulated / "report.html", "requirement")}
    # Case 2 overshoots by 31 % (reading R15): the 10 % requirement fails, the others pass
    assert verdicts == {"failure rate": "pass", "overshoot_pct": "fail", "IAE": "pass"}


def _rows(path: Path, first_header: str):
    """(ref, value, verdict class, first cell text) of each row of the tables whose first
    column is ``first_header``."""
    html = path.read_text()
    out = []
    for tab in re.findall(r"<table.*?</table>", html, re.S):
        if f"<th>{first_header}</th>" not in tab:
            continue
        for row in re.findall(r"<tr>(.*?)</tr>", tab, re.S)[1:]:
            cells = Cells()
            cells.feed(f"<table><tr>{row}</tr></table>")
            verdict = next((c[2] for c in cells.cells if c[2] in ("pass", "fail")), None)
            out.append((cells.cells[2][0], cells.cells[2][1], verdict, cells.cells[0][3]))
    return out


def test_compare_report(compared):
    check_self_contained(compared / "report.html")
    check_numbers(compared, minimum=45)
    html = (compared / "report.html").read_text()
    assert html.count("<img") == 2
    # the sliding-mode controller gets its reaching check, pid and lqi do not; the trims
    # of the nonlinear plant are there with their fin authority
    checks = json.loads((compared / "checks.json").read_text())["scenarios"][0]
    assert [("reaching" in r) for r in checks["runs"]] == [True, False, False]
    assert checks["trim"] and all(0 < t["fin_margin_deg"] <= 15 for t in checks["trim"])
    assert len(_rows(compared / "report.html", "flight")) == len(checks["trim"])


def test_campaign_report_flies_the_worst_and_median_cases_again(campaign):
    path = campaign / "report.html"
    check_self_contained(path)
    check_numbers(campaign, minimum=80)
    html = path.read_text()
    reproduced = re.findall(r'<td class="(pass|fail)">(yes, exactly|NO)</td>', html)
    assert len(reproduced) == 4 and all(v == "yes, exactly" for _, v in reproduced)
    # the answer: best per metric and the pairs on IAE, their p-values read from paired.csv
    assert "The answer" in html and "Best on each metric" in html
    assert "paired.csv:afsmc/pid/IAE/p_holm" in html or "paired.csv:pid/afsmc/IAE/p_holm" in html
    rows = _rows(path, "requirement")
    assert len(rows) == 6                       # 3 requirements x 2 controllers
    # the failure rate's verdict is the summary's rate against 0 %
    df = load(campaign)
    failed = df.groupby("controller")["failed"].sum().to_dict()
    failure_rows = [r for r in rows if r[3].startswith("failure rate")]
    assert [r[2] for r in failure_rows] == ["pass" if failed[c] == 0 else "fail"
                                            for c in ("pid", "afsmc")]


def test_tuning_report(tmp_path):
    from test_tune import _files
    from afsmc.tune import load_setup, run_tuning
    camp = _files(tmp_path)
    run_tuning(load_setup(str(camp), ["lqr"]), tmp_path / "out", 4, workers=2, progress=False)
    assert main(["report", str(tmp_path / "out")]) == 0
    check_self_contained(tmp_path / "out" / "report.html")
    check_numbers(tmp_path / "out", minimum=10)
    html = (tmp_path / "out" / "report.html").read_text()
    assert "best.toml" in html and html.count("<img") == 2


# -- in a real browser -----------------------------------------------------------------
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)
PROBE = """<script>window.addEventListener("load", function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }
  document.body.setAttribute("data-images", imgs.length + "/" + ok);
});</script></body>"""


@pytest.mark.skipif(CHROMIUM is None, reason="no headless Chromium on this machine (Debian: "
                    "apt-get install chromium; .ci/run installs it)")
def test_report_renders_in_headless_chromium(simulated, tmp_path):
    """The page as a browser draws it: not blank, every figure decoded. The probe script is
    added to a copy (the report itself has no script)."""
    html = (simulated / "report.html").read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", PROBE))
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
             "--virtual-time-budget=5000"]
    dom = subprocess.run([*flags, "--dump-dom", probe.as_uri()], capture_output=True,
                         text=True, timeout=120).stdout
    n = html.count("<img")
    assert n >= 1 and f'data-images="{n}/{n}"' in dom, dom[-400:]
    shot = tmp_path / "page.png"
    subprocess.run([*flags, "--window-size=1200,1600", f"--screenshot={shot}",
                    (simulated / "report.html").as_uri()], capture_output=True, timeout=120)
    import matplotlib.image as mpimg
    img = mpimg.imread(shot)[..., :3]
    assert img.shape[0] == 1600 and img.shape[1] == 1200
    assert img.std() > 0.05                       # text, tables, figures: not one colour
    assert (img.min(axis=2) < 0.3).mean() > 0.005  # dark ink on the page


# -- requirements ----------------------------------------------------------------------
@pytest.mark.parametrize("table, key, found", [
    ({"nope": 1.0}, "requirements.nope", "an unknown key"),
    ({"IAE": True}, "requirements.IAE", "True"),
    ({"IAE": {"max": 1.0, "statistic": "mean"}}, "requirements.IAE.statistic", "'mean'"),
    ({"IAE": {"statistic": "p95"}}, "requirements.IAE.max", "missing"),
    ({"IAE": {"max": 1.0, "lo": 0}}, "requirements.IAE.lo", "an unknown key"),
    ({"failure_pct": 120.0}, "requirements.failure_pct", "120.0"),
    ({"failure_pct": {"max": 1.0, "statistic": "p95"}}, "requirements.failure_pct.statistic",
     "'p95'"),
    ({"IAE": float("inf")}, "requirements.IAE", "inf"),
])
def test_bad_requirements_are_refused_naming_file_and_key(table, key, found):
    with pytest.raises(InputError) as err:
        parse_requirements(table, "f.toml")
    assert err.value.source == "f.toml" and err.value.key == key and found in err.value.found


def test_simulate_refuses_a_bad_requirements_table_before_it_runs(tmp_path, capsys):
    path = _scenario_with_requirements(tmp_path)
    path.write_text(path.read_text().replace("overshoot_pct = 10.0", "overshot = 10.0"))
    assert main(["simulate", str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "requirements.overshot" in err and "case2_req.toml" in err
    assert not (tmp_path / "run").exists()


def test_report_refuses_what_is_not_an_output_folder(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "a.txt").write_text("hello")
    assert main(["report", str(tmp_path / "x")]) == 2
    assert "marker" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert not (tmp_path / "x" / "report.html").exists()


def test_requirements_file_overrides_the_folders_own(simulated, tmp_path):
    other = tmp_path / "req.toml"
    other.write_text("[requirements]\novershoot_pct = 50.0\n")
    try:
        write_report(simulated, (json.loads('{"overshoot_pct": 50.0}'), str(other)))
        rows = _rows(simulated / "report.html", "requirement")
        assert [(r[3], r[2]) for r in rows] == [("overshoot_pct <= 50", "pass")]
    finally:
        write_report(simulated)


# -- the checks' numerics --------------------------------------------------------------
def _design(P=2.0, Q=2.3, rho=1.0, sigma=1.5) -> SMCDesign:
    one = np.array([[1.0]])
    return SMCDesign(M=np.eye(4), C1=np.ones((1, 3)), B2=one, K=one, H=np.eye(3),
                     L=np.ones((1, 3)), K_star=-one, Q=Q * one, P=P * one,
                     riccati_residual=0.0, rho=rho, sigma=sigma, r_D2=0.8,
                     sliding_poles=np.array([-1.0, -2.0, -3.0]))


def test_boundary_layer_is_eq25s_ball():
    assert boundary_layer(_design()) == pytest.approx(math.sqrt(2 * 1.0 * 1.5 / 2.3))
    assert boundary_layer(_design(rho=0.0)) == 0.0


def test_reaching_check_counts_rises_of_V_outside_the_layer_only():
    d = _design()
    s_b = boundary_layer(d)
    decaying = 5.0 * np.exp(-np.linspace(0, 5, 501))
    r = reaching_check(decaying, d)
    assert r["not_decreasing"] == 0 and r["outside"] == int(np.sum(decaying[:-1] > s_b))
    # a rise outside the layer counts, a rise inside does not, a sign change that keeps |s|
    s = np.array([3.0, 2.0, 2.5, -2.5, 0.5, 0.9, 0.1])
    r = reaching_check(s, d)
    assert (r["outside"], r["not_decreasing"]) == (4, 2)   # 2 -> 2.5 and 2.5 -> -2.5
    assert r["share_not_decreasing"] == 0.5


def test_the_readings_index_matches_docs_paper_reading():
    doc = " ".join((REPO / "docs" / "paper-reading.md").read_text().split())
    for tag, title, _ in READINGS:
        assert f"**{tag} - {title}.**" in doc or f"**{tag} - {title}**" in doc, tag
    tags = set(re.findall(r"\*\*(R\d+) - ", doc))
    assert tags == {t for t, _, _ in READINGS}


def test_the_readme_command_for_a_report_is_documented():
    readme = (REPO / "README.md").read_text()
    assert "afsmc report" in readme and (REPO / "docs" / "report.md").is_file()


def test_a_paper_report_and_its_manifest_import_no_campaign_machinery():
    """The paper's page and its manifest name the campaign metrics and pyarrow's version
    without importing pyarrow or scipy.stats (0.5-0.7 s of a warm afsmc paper); once pyarrow
    is imported, the manifest's version is the module's own."""
    code = ("import sys\n"
            "from afsmc.report.build import page_builder\n"
            "from afsmc.outputs import library_versions\n"
            "page_builder('paper'); page_builder('simulate'); v = library_versions()\n"
            "heavy = sorted(m for m in ('pyarrow', 'scipy.stats', 'optuna') if m in sys.modules)\n"
            "assert not heavy, heavy\n"
            "import pyarrow, numba, numpy, scipy, pydantic\n"
            "assert v == library_versions(), (v, library_versions())\n"
            "assert v['pyarrow'] == pyarrow.__version__ and v['numba'] == numba.__version__\n"
            "from afsmc.report.build import PAGES\n"
            "assert all(page_builder(k).__name__ == PAGES[k][1] for k in PAGES)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
