"""The HTML reports in a real browser: headless Chromium opens each kind of report.

Each report (simulate, compare, a horizon study, identify; made here with short runs) is loaded
with a small check injected before everything else: it collects uncaught errors and
``console.error`` calls and, once the page has loaded, writes which figures rendered an SVG
into the DOM that ``--dump-dom`` prints. The screenshot of the same load must not be blank.
Chromium's own console log (stderr) must hold no uncaught error either.

Locally the tests skip (with the reason) where no Chromium is installed; in CI (``CI=true``)
they fail instead.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from truckcool.cli.main import main

CHECK_JS = """<script>
window.__tcErrors = [];
window.addEventListener('error', e => window.__tcErrors.push('uncaught: ' + e.message));
(function () {
  const orig = console.error;
  console.error = function (...a) { window.__tcErrors.push('console.error: ' + a.join(' '));
                                    orig.apply(console, a); };
})();
window.addEventListener('load', () => setTimeout(() => {
  const figures = {};
  document.querySelectorAll('.tc-figure').forEach(d => {
    figures[d.dataset.figure] = {
      container: !!d.querySelector('.plot-container'),
      svg: d.querySelectorAll('svg.main-svg').length,
      traces: d.querySelectorAll('g.trace').length};
  });
  const tables = [...document.querySelectorAll('table[data-table]')].map(t => t.dataset.table);
  const out = document.createElement('pre');
  out.id = 'tc-check';
  out.textContent = JSON.stringify({errors: window.__tcErrors, figures: figures,
                                    tables: tables, plotly: typeof window.Plotly});
  document.body.appendChild(out);
}, 0));
</script>"""


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    reason = "no Chromium found (install the Debian package `chromium`; .ci/run does)"
    if os.environ.get("CI") == "true":
        pytest.fail(reason)
    pytest.skip(reason)


def open_in_chromium(page: Path, tmp: Path) -> tuple[dict, np.ndarray, str]:
    """Load ``page`` (with :data:`CHECK_JS` injected) in headless Chromium.

    Returns the check's JSON, the screenshot's pixels and Chromium's stderr log.
    """
    browser = _chromium()
    text = page.read_text(encoding="utf-8")
    checked = tmp / f"{page.stem}-checked.html"
    checked.write_text(text.replace("<head>", "<head>" + CHECK_JS, 1), encoding="utf-8")
    shot = tmp / f"{page.stem}-shot.png"
    proc = subprocess.run(
        [browser, "--headless", "--disable-gpu", "--no-sandbox", "--enable-logging=stderr",
         "--v=0", "--hide-scrollbars", "--window-size=1280,1800",
         "--virtual-time-budget=15000", "--dump-dom", f"--screenshot={shot}",
         checked.as_uri()], capture_output=True, text=True, timeout=120, cwd=tmp)
    match = re.search(r'<pre id="tc-check">(.*?)</pre>', proc.stdout, re.S)
    assert match, f"the page's check did not run; chromium stderr:\n{proc.stderr[-2000:]}"
    from matplotlib.image import imread

    return json.loads(html.unescape(match.group(1))), imread(shot), proc.stderr


def _assert_rendered(check: dict, stderr: str, pixels: np.ndarray, figures: dict[str, int],
                     tables: list[str]) -> None:
    """No errors; each figure has a plot container, an SVG and at least ``n`` traces."""
    assert check["errors"] == [] and check["plotly"] == "object"
    console = [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]
    assert not [ln for ln in console if "Uncaught" in ln or "Error" in ln], console
    for name, n_traces in figures.items():
        fig = check["figures"].get(name)
        assert fig is not None, f"figure {name} missing: {sorted(check['figures'])}"
        assert fig["container"] and fig["svg"] >= 1 and fig["traces"] >= n_traces, (name, fig)
    assert set(tables) <= set(check["tables"]), (tables, check["tables"])
    gray = pixels[..., :3].mean(axis=-1)
    assert gray.std() > 0.05  # text, tables and lines on white, not a blank page
    assert (gray < 0.9).mean() > 0.01


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> dict[str, Path]:
    """One output folder of each kind, from the shortest runs that make a full report."""
    root = tmp_path_factory.mktemp("reports")
    runs = {
        "simulate": ["simulate", "--controller", "pi", "--duration", "300"],
        "compare": ["compare", "--cycles", "selv-like", "--ambients", "40", "--duration", "300",
                    "--jobs", "1", "--no-progress", "--no-figures"],
        "horizons": ["study", "horizons", "--only", "T3", "--duration", "300", "--jobs", "1",
                     "--no-progress", "--no-figures"],
        "identify": ["identify", "--synthetic", "--hours", "1"],
    }
    for kind, argv in runs.items():
        assert main([*argv, "--out", str(root / kind)]) == 0, kind
    return {kind: root / kind / "report.html" for kind in runs}


def test_the_check_sees_a_javascript_error(tmp_path):
    """The injected check is not blind: a page that throws reports the error."""
    page = tmp_path / "bad.html"
    page.write_text("<html><head></head><body><p>x</p><script>notDefined();</script>"
                    "</body></html>")
    check, _, stderr = open_in_chromium(page, tmp_path)
    assert any("notDefined" in e for e in check["errors"]) and "Uncaught" in stderr


def test_simulate_report_renders(reports, tmp_path):
    check, pixels, stderr = open_in_chromium(reports["simulate"], tmp_path)
    # T_cl1, fan, pump, power, E_CS (one controller) + speed + heat load
    _assert_rendered(check, stderr, pixels, {"timeseries": 7, "energy": 2},
                     ["summary", "paper-energy-1", "paper-components-1", "provenance"])


def test_compare_report_renders(reports, tmp_path):
    check, pixels, stderr = open_in_chromium(reports["compare"], tmp_path)
    # three controllers x five signals + speed + heat load
    _assert_rendered(check, stderr, pixels, {"overlay-1": 17, "energy": 2},
                     ["tables-1", "tables-2", "provenance"])


def test_study_report_renders(reports, tmp_path):
    check, pixels, stderr = open_in_chromium(reports["horizons"], tmp_path)
    _assert_rendered(check, stderr, pixels, {"overlay-1": 7, "energy": 2},
                     ["tables-1", "provenance"])


def test_identify_report_renders(reports, tmp_path):
    check, pixels, stderr = open_in_chromium(reports["identify"], tmp_path)
    # measured and simulated for T_cl1, T_M, T_oil
    _assert_rendered(check, stderr, pixels, {"validation": 6},
                     ["parameters", "metrics", "fit", "provenance"])


def test_report_contents_without_a_browser(reports):
    """What each page says (checked on the file; the rendering is checked above)."""
    compare = reports["compare"].read_text(encoding="utf-8")
    body = compare[compare.index("</head>"):]
    assert "0.03234" in body and "0.03640" in body  # Table 12 at 40 degC: NMPC, PI
    for name in ("NMPC", "PI (paper)", "RB"):
        assert f'"name":"{name}"' in body.replace(": ", ":")
    assert "degC" not in body and "<td>PI (paper)</td>" in body  # tables use legend names
    ident = reports["identify"].read_text(encoding="utf-8")
    body = ident[ident.index("</head>"):]
    assert "95 % interval" in body and "paper R\u00b2 (Table 5)" in body and "0.91" in body
    assert 'data-figure="validation"' in body
    study = reports["horizons"].read_text(encoding="utf-8")
    assert "327" in study and "17.80" in study  # Table 6, T3: the paper's t_WC and E_CS
