"""The report page's what-if section (issue 30), checked in a real browser.

Reference: mechtol's own first-order answers with the same tolerances on the command line
(``analyze --method dlm --tol``, ``sweep --tol``), computed in Python; the page's script must give
them to 1e-9 relative. Headless Chromium loads the page with tolerances in the URL's fragment and
dumps the DOM, from which the unrounded result is read back. It skips only where no browser is.
"""

import html
import json
import re
import subprocess

import pytest

from mechtol.cli import main

from support import CHROMIUM_FLAGS
from support import browser as find_browser


def _browser():
    return find_browser("the page's script is checked in a browser only")


def _page(tmp_path, problem, *args):
    out = tmp_path / problem.stem
    assert main(["report", str(problem), "--out", str(out), "--format", "html", "--quiet", *args]) == 0
    return out / "report.html"


def _live(browser, page, tmp_path, tolerances: dict, screenshot=None) -> dict:
    fragment = "#tol=" + ",".join(f"{k}:{v!r}" for k, v in tolerances.items())
    flags = [*CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([browser, *flags, "--dump-dom", page.as_uri() + fragment], check=True, capture_output=True,
                         text=True, timeout=120).stdout
    if screenshot is not None:     # a test artifact (kept in tmp_path), never a result
        subprocess.run([browser, *flags, f"--screenshot={screenshot}", "--window-size=1100,9000",
                        page.as_uri() + fragment], check=True, capture_output=True, timeout=120)
    m = re.search(r'<script type="application/json" id="mechtol-whatif-result">(.*?)</script>', dom, re.S)
    assert m, "the page wrote no result"
    return json.loads(html.unescape(m.group(1)))


def _cli(capsys, *argv) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


REL = 1e-9      # the same sums in another order: round-off only


@pytest.fixture(scope="module")
def browser():
    return _browser()


@pytest.mark.parametrize("tolerances", [{"r2": 0.02}, {"r2": 0.05, "r1": 0.012, "r4": 0.02}])
def test_the_fig41_page_gives_the_command_lines_numbers(browser, problems, tmp_path, capsys, tolerances):
    # thesis Fig. 4.1 at theta6 = 120 deg: worst case, RSS, contributions and the ellipse against
    # `mechtol analyze --tol ... --method dlm`, the band against `mechtol sweep --tol ...`
    fig41 = problems / "fourbar_fig41.toml"
    page = _page(tmp_path, fig41, "--at", "theta6=120", "--samples", "2000")
    live = _live(browser, page, tmp_path, tolerances, screenshot=tmp_path / "whatif.png")
    tol = [a for k, v in tolerances.items() for a in ("--tol", f"{k}={v!r}")]
    dlm = _cli(capsys, "analyze", str(fig41), "--at", "theta6=120", "--method", "dlm", *tol)
    assert live["tolerances"] == {"r1": 0.03, "r2": 0.03, "r3": 0.03, "r4": 0.03, **tolerances}
    for key in ("worst_case", "rss"):
        assert live[key] == pytest.approx(dlm[key], rel=REL), key
    for o, shares in dlm["contribution"].items():
        assert live["contribution"][o] == pytest.approx(shares, rel=REL), o
    for key in ("sigma1", "sigma2", "theta_R_deg"):
        assert live["ellipse"][key] == pytest.approx(dlm["ellipse"][key], rel=REL), key
    band = _cli(capsys, "sweep", str(fig41), *tol)
    assert live["band"]["values"] == pytest.approx(band["values"], rel=1e-15)
    for key in ("max_normal_error", "worst_case_normal_error"):
        assert live["band"][key] == pytest.approx(band[key], rel=REL), key
    assert (tmp_path / "whatif.png").stat().st_size > 10_000


def test_the_rejects_use_the_tails(browser, problems, tmp_path, capsys):
    # the toggle press has spec limits 89.99 .. 90.01: its first-order rejects are a tail of a few ppm,
    # where 1 - Phi would lose the digits; and the page warns, as its Monte Carlo section does, that
    # the first-order model is not to be trusted here
    toggle = problems / "toggle_press.toml"
    page = _page(tmp_path, toggle, "--samples", "20000")
    for tolerances in ({"r2": 0.004}, {"dtheta": 0.3, "e": 0.002}):
        live = _live(browser, page, tmp_path, tolerances)
        tol = [a for k, v in tolerances.items() for a in ("--tol", f"{k}={v!r}")]
        dlm = _cli(capsys, "analyze", str(toggle), "--method", "dlm", *tol)
        assert live["rejects"]["x"] == pytest.approx(dlm["rejects"]["x"]["first_order"], rel=REL)
        assert live["worst_case"] == pytest.approx(dlm["worst_case"], rel=REL)
    text = page.read_text()
    assert 'class="note wi-warning">Warning: x: the first-order model gives' in text


def test_the_cost_follows_the_cost_models(browser, problems, tmp_path, capsys):
    # the force gauge's [allocation] states its cost per sigma (ratio = 1): the page prices the
    # allocated quantity as mechtol does
    from mechtol import load

    gauge = problems / "force_gauge.toml"
    page = _page(tmp_path, gauge, "--samples", "2000")
    live = _live(browser, page, tmp_path, {"h": 0.09})
    model = load(gauge).with_tolerances({"h": 0.09}, keep_ratio=True)
    expected = sum(float(c(model.parameters[n].sigma * (c.ratio or 3))) for n, c in model.costs.items())
    assert live["cost"] == pytest.approx(expected, rel=REL)


def test_the_page_works_offline_and_without_script(problems, tmp_path):
    page = _page(tmp_path, problems / "fourbar_fig41.toml", "--samples", "2000").read_text()
    assert not re.search(r'<(script|link|img)[^>]+(src|href)="(https?:)?//', page)     # nothing fetched
    section = page[page.index("What if: the tolerances, live"):]
    # with JavaScript off the cells hold the declared tolerances' answers (mechtol's own numbers)
    worst = re.search(r'class="wi-worst" data-name="P.x">([^<]+)<', section).group(1)
    assert float(worst) == pytest.approx(0.1005, abs=5e-5)       # Fig. 4.2's DLM box, +-0.1005 cm
