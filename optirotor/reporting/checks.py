"""The margin table of `optirotor check` and its JUnit XML (one test case per check).

Examples
--------
>>> rows = [{"name": "cruise: critical 109.75 Hz", "kind": "separation_margin",
...          "passed": True, "value": 0.268, "required": 0.15}]
>>> print(check_table(rows))
  check                                           value    required margin left  result
  cruise: critical 109.75 Hz                     26.8 %      15.0 %     11.8 pp  PASS
"""

from __future__ import annotations

import xml.etree.ElementTree as ET


def _cells(check: dict) -> tuple[str, str, str]:
    """(value, required, margin left) of one check, in its own unit."""
    value, required = check["value"], check["required"]
    if check["kind"] == "separation_margin":
        return f"{100 * value:.1f} %", f"{100 * required:.1f} %", \
            f"{100 * (value - required):.1f} pp"
    if check["kind"] == "bearing_force":
        return f"{value:.4g} N", f"{required:.4g} N", f"{required - value:.4g} N"
    return f"{value:.4g}", f"{required:.4g}", f"{value - required:.4g}"


def check_table(checks: list[dict]) -> str:
    """One line per check: name, value, required, margin left, PASS/FAIL."""
    lines = [f"  {'check':<42}{'value':>11}{'required':>12}{'margin left':>12}  result"]
    for check in checks:
        value, required, left = _cells(check)
        lines.append(f"  {check['name']:<42}{value:>11}{required:>12}{left:>12}  "
                     f"{'PASS' if check['passed'] else 'FAIL'}")
    if not checks:
        lines.append("  (no checks declared)")
    return "\n".join(lines)


def junit_xml(outcomes: list[dict]) -> str:
    """JUnit XML of several problem files: a test suite per file, a test case per check
    (a failed check is a <failure>), and an <error> case for a file that could not be
    analysed. ``outcomes``: [{"file", "name", "checks": [...] | None, "error": str | None}].
    """
    root = ET.Element("testsuites", name="optirotor check")
    totals = {"tests": 0, "failures": 0, "errors": 0}
    for outcome in outcomes:
        suite = ET.SubElement(root, "testsuite", name=outcome["name"] or outcome["file"],
                              file=outcome["file"])
        counts = {"tests": 0, "failures": 0, "errors": 0}
        if outcome.get("error"):
            case = ET.SubElement(suite, "testcase", classname=f"optirotor.{outcome['file']}",
                                 name="analysis", time="0")
            ET.SubElement(case, "error", message=outcome["error"]).text = outcome["error"]
            counts["tests"] += 1
            counts["errors"] += 1
        for check in outcome.get("checks") or []:
            case = ET.SubElement(suite, "testcase", classname=f"optirotor.{outcome['name']}",
                                 name=check["name"], time="0")
            value, required, left = _cells(check)
            if not check["passed"]:
                text = f"{check['kind']}: value {value}, required {required}, margin {left}"
                ET.SubElement(case, "failure", message=text, type=check["kind"]).text = text
                counts["failures"] += 1
            counts["tests"] += 1
        for key, count in counts.items():
            suite.set(key, str(count))
            totals[key] += count
    for key, count in totals.items():
        root.set(key, str(count))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"
