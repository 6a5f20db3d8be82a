"""The report page (issue 19), read as a reader would: parsed, its images decoded, nothing external."""

import base64
import io
import subprocess
from html.parser import HTMLParser

import matplotlib.image
import numpy as np
import pytest

import mechtol
from mechtol.cli import main
from support import CHROMIUM_FLAGS, browser

SECTIONS = ["The problem", "The nominal position", "Sensitivities and stack-ups", "Worst case and the error ellipse",
            "Monte Carlo through the nonlinear equations", "Over the cycle", "Tolerance allocation",
            "What to tighten, what to relax", "Provenance"]


class _Reader(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self.images, self.external, self.h2, self._in_h2, self._table = [], [], [], [], False, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = {"th": 0, "td": 0}
            self.tables.append(self._table)
        elif tag in ("th", "td") and self._table is not None:
            self._table[tag] += 1
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag in ("link", "iframe", "object", "embed") or (tag == "script" and "src" in a):
            self.external.append(tag)             # the what-if section's script is inline (issue 30)
        for key in ("src", "href"):
            if key in a and a[key] and not a[key].startswith(("data:", "#")):
                self.external.append(a[key])
        if tag == "h2":
            self._in_h2 = True
            self.h2.append("")

    def handle_endtag(self, tag):
        if tag == "h2":
            self._in_h2 = False

    def handle_data(self, data):
        if self._in_h2:
            self.h2[-1] += data


@pytest.fixture(scope="module")
def page(tmp_path_factory, problems):
    out = tmp_path_factory.mktemp("report")
    assert main(["report", str(problems / "fourbar_fig41.toml"), "--format", "html", "--out", str(out),
                 "--samples", "4000", "--quiet"]) == 0
    return (out / "report.html").read_text(encoding="utf-8")


def test_page_has_every_section_and_nothing_external(page):
    r = _Reader()
    r.feed(page)
    assert [h for h in SECTIONS if h not in r.h2] == []
    assert r.external == []                      # no script, style sheet, font or link outside the file
    assert r.tables and all(t["th"] > 0 for t in r.tables)      # every table has a header
    assert "mechtol" in page and "SHA-256" in page


def test_every_image_decodes(page):
    r = _Reader()
    r.feed(page)
    assert len(r.images) >= 4
    for src in r.images:
        assert src.startswith("data:image/png;base64,")
        data = base64.b64decode(src.split(",", 1)[1], validate=True)
        img = matplotlib.image.imread(io.BytesIO(data), format="png")
        assert img.shape[0] > 100 and img.shape[1] > 100 and np.ptp(img) > 0      # not blank


def test_page_renders_in_chromium(page, tmp_path):
    chromium = browser("the page is checked by its parse")
    html_file = tmp_path / "report.html"
    html_file.write_text(page, encoding="utf-8")
    png = tmp_path / "shot.png"
    subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={png}",
                    "--window-size=1200,12000", html_file.as_uri()], check=True, capture_output=True, timeout=120)
    img = matplotlib.image.imread(png)
    assert np.ptp(img) > 0
    rows = np.flatnonzero(np.ptp(img[..., :3], axis=(1, 2)) > 0)
    assert rows.max() > 4000                     # every section's content, not a blank or a stub


def test_csv_tables(tmp_path, problems):
    assert main(["report", str(problems / "linear_stack.toml"), "--format", "csv", "--out", str(tmp_path),
                 "--samples", "2000", "--quiet"]) == 0
    import csv

    rows = list(csv.reader((tmp_path / "sensitivity.csv").open()))
    assert rows[0] == ["output", "housing", "a", "b", "c"] and rows[1][0] == "gap"
    assert [float(v) for v in rows[1][1:]] == [1.0, -1.0, -1.0, -1.0]
    assert (tmp_path / "capability.csv").exists() and (tmp_path / "rejects.csv").exists()


def test_results_display_in_a_notebook(fig41):
    model = fig41
    sol = mechtol.solve(model)
    result = mechtol.compare(sol, samples=1000)
    for obj in (sol, result.sensitivity, result, result.mc, mechtol.allocate(model)):
        r = _Reader()
        r.feed(obj._repr_html_())
        assert len(r.tables) == 1 and r.tables[0]["th"] > 0 and r.tables[0]["td"] > 0, type(obj)


def test_advice_is_computed(fig41):
    from mechtol.present.page import advice

    model = fig41
    result = mechtol.compare(mechtol.solve(model), methods=["dlm"])
    lines = advice(result)
    # r4 takes the largest share of P.y's variance (thesis Appendix A's matrix): it is named first
    assert lines[1].startswith("P.y: tighten first r4")


def test_a_sweep_that_fails_is_said_on_the_page(tmp_path, problems):
    # issue 25: the section "Over the cycle" used to vanish when the sweep failed; it says where and why
    text = (problems / "fourbar_fig41.toml").read_text().replace("r6 = 0.5", "r6 = 1.5")   # a crank too long
    path = tmp_path / "long_crank.toml"
    path.write_text(text)
    assert main(["report", str(path), "--format", "html", "--out", str(tmp_path / "out"), "--samples", "1000",
                 "--quiet"]) == 0
    page = (tmp_path / "out" / "report.html").read_text()
    r = _Reader()
    r.feed(page)
    assert "Over the cycle" in r.h2
    assert "The sweep over the cycle failed: theta6: the mechanism cannot be assembled beyond theta6 = 326.17" in page
    assert main(["report", str(path), "--format", "csv", "--out", str(tmp_path / "csv"), "--samples", "1000",
                 "--quiet"]) == 0
    assert "cannot be assembled beyond" in (tmp_path / "csv" / "failed.csv").read_text()


def test_a_second_order_that_cannot_run_says_why(problems):
    # compare used to drop the second-order result on any error; its reason is in the record and page
    from mechtol.present.page import report_html
    from mechtol.present.records import comparison_record

    text = (problems / "slider_crank_clearance.toml").read_text().replace(
        'x      = { expr = "x", unit = "mm" }', 'x      = { expr = "x", unit = "mm", lsl = 85, usl = 87 }')
    model = mechtol.loads(text)                 # a spec limit: the comparison tries the second order
    result = mechtol.compare(mechtol.solve(model), methods=("dlm",))
    assert "clearance" in result.skipped["second_order"]
    assert comparison_record(result)["skipped"]["second_order"] == result.skipped["second_order"]
    assert "second_order skipped:" in report_html(result)


def test_the_page_shows_the_lockup_share_of_the_sweep(tmp_path, problems):
    # issue 35: the share of builds that cannot run the whole sweep, on the page under the band; the
    # same numbers as mechtol.lockup on the same sweep, samples and seed (the Grashof edge: 0.621 %)
    path = problems / "fourbar_grashof_edge.toml"
    assert main(["report", str(path), "--out", str(tmp_path), "--samples", "3000", "--seed", "4", "--format", "html",
                 "--quiet"]) == 0
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    model = mechtol.load(path)
    r = mechtol.lockup(mechtol.sweep(model, "theta2"), samples=3000, seed=4)
    assert 0 < r.locked < 3000
    assert (f"lock-up: {100 * r.monte_carlo:.3g} % of builds cannot run the whole sweep ({r.locked} of 3000 "
            "samples;") in page
    assert f"first order {100 * r.first_order:.3g} %" in page
