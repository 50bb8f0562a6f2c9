"""`optirotor report`: one self-contained HTML file, seen as a person sees it (Chromium)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest
from conftest import ROOT

import optirotor
from optirotor.optimize.driver import optimize
from optirotor.reporting.html import write_report
from optirotor.results.optimization import save

pytestmark = pytest.mark.figures  # pages and figures: the native kernel only (.ci/run)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PROBE = """<script>window.addEventListener('load', () => { const im = [...document.images];
document.title = 'images=' + im.length + ' broken=' +
im.filter(i => !(i.complete && i.naturalWidth > 0)).length; });</script></body>"""


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """A report of an analysis result and one of an optimisation directory."""
    out = tmp_path_factory.mktemp("reports")
    result = out / "two_disk.json"
    optirotor.analyze(optirotor.load_problem(ROOT / "problems" / "two_disk_rotor.toml")
                      ).save(result)
    design = out / "design"
    save(optimize(optirotor.load_problem(ROOT / "problems" / "jeffcott_design.toml")), design)
    return {"analysis": write_report(result, out / "analysis.html"),
            "optimisation": write_report(design, out / "optimisation.html", figures="svg")}


def test_report_is_self_contained_with_every_section(reports):
    text = reports["analysis"].read_text()
    for heading in ("Summary", "Critical speeds", "Margins", "Input data",
                    "Rotor mass and static bearing loads", "Model", "Campbell diagram",
                    "Stability and mode shapes", "Critical speed maps and supports",
                    "Unbalance response and bearing forces"):
        assert f"<h2>{heading}</h2>" in text
    sources = re.findall(r"<img[^>]* src='([^']*)'", text)
    result = optirotor.AnalysisResult.load(reports["analysis"].with_name("two_disk.json"))
    maps = sum(k in result.extras for k in ("critical_speed_map", "support_critical_speed_map"))
    # model, Campbell, log dec, modes at rest, the maps, response and phase, bearing forces;
    # a result file alone has no model to compute the modes at the criticals from
    assert len(sources) == 6 + maps
    assert all(s.startswith("data:image/png;base64,") for s in sources)
    assert "http://" not in text and "https://" not in text  # opens without a network
    design = reports["optimisation"].read_text()
    for heading in ("Optimisation", "Before and after"):
        assert f"<h2>{heading}</h2>" in design
    # the directory's optimized.toml is the design's problem: its static loads and the mode
    # shapes at its critical speeds are in the report
    assert "id='static-loads'" in design and "Mode shape at each critical speed" in design
    beside = list(reports["optimisation"].parent.glob("optimisation_*.svg"))
    assert len(beside) == len(re.findall(r"<img", design))


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed (Debian package "
                    "'chromium'): the rendered-report check needs a browser")
@pytest.mark.parametrize("kind", ["analysis", "optimisation"])
def test_report_renders_in_chromium_with_no_broken_image(reports, kind, tmp_path):
    # the page as Chromium loads it: a probe script counts the images and those that did
    # not decode (complete with a natural width) and writes both into the title
    page = tmp_path / "probe.html"
    page.write_text(reports[kind].read_text().replace("</body>", PROBE))
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--virtual-time-budget=20000", "--dump-dom", page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    title = re.search(r"<title>(.*?)</title>", done.stdout)
    assert title, done.stderr[-2000:]
    images = len(re.findall(r"<img", reports[kind].read_text()))
    assert title.group(1) == f"images={images} broken=0"


@pytest.mark.parametrize("partial", ["analysis_after.json", "analysis_before.json"])
def test_an_optimisation_directory_with_a_checks_only_analysis_is_refused(tmp_path, partial):
    # save() never writes one; a directory made by hand (or by other code) can hold one,
    # and a report would find no Campbell diagram or maps in it to draw
    problem = optirotor.load_problem(ROOT / "problems" / "jeffcott.toml")
    design = tmp_path / "design"
    design.mkdir()
    (design / "optimization.json").write_text("{}")
    for name in ("analysis_after.json", "analysis_before.json"):
        optirotor.analyze(problem).save(design / name)
    quick = optirotor.analyze(problem, scope="checks")
    (design / partial).write_text(json.dumps(quick.to_dict()))
    with pytest.raises(optirotor.ProblemError, match=r"'checks'-only analysis \(it lacks "
                       r"natural_frequencies_hz, campbell.*\); .*optirotor optimize --out DIR "
                       r"\(it runs the full analysis") as info:
        write_report(design, tmp_path / "report.html")
    assert info.value.file == str(design / partial)
    assert not (tmp_path / "report.html").exists()


@pytest.mark.parametrize("name", ["optimization.json", "analysis_before.json",
                                  "analysis_after.json"])
@pytest.mark.parametrize("damage", ["cut", "not an object"])
def test_an_optimisation_directory_with_a_corrupt_file_is_refused_naming_it(tmp_path, name,
                                                                             damage, capsys):
    # a copy of the bundled optimisation directory, one of its files cut off mid-way (a disk
    # full, a copy interrupted) or valid JSON of the wrong shape: an input error naming that
    # file, exit 2, not a traceback
    from optirotor import cli

    design = shutil.copytree(ROOT / "results" / "aero_hp_rotor_design", tmp_path / "design")
    corrupt = design / name
    text = corrupt.read_text()
    corrupt.write_text(text[:len(text) // 2] if damage == "cut" else "[1, 2]")
    with pytest.raises(optirotor.ProblemError, match=r"not an optirotor result file \(.*\); "
                       r"write the directory again with optirotor optimize --out DIR") as info:
        write_report(design, tmp_path / "report.html")
    assert info.value.file == str(corrupt)
    assert cli.main(["report", str(design), "--out", str(tmp_path / "report.html")]) == 2
    assert capsys.readouterr().err.startswith(f"error: {corrupt}: not an optirotor result")
    assert not (tmp_path / "report.html").exists()
