"""Short human summary of an analysis result (text, for the terminal)."""

from __future__ import annotations

from optirotor.results.analysis import AnalysisResult


def analysis_summary(result: AnalysisResult) -> str:
    """Model size, first natural frequencies, critical speeds, peak bearing forces, checks."""
    model = result.extras.get("model", {})
    lines = [f"{result.name}: {result.dof} lateral dofs, {model.get('elements', '?')} "
             f"{model.get('element', '')} shaft elements, {len(model.get('nodes_z_m', []))} nodes"]
    if result.natural_frequencies_hz is None:  # a checks-only analysis skips them
        lines.append(f"natural frequencies at rest: not computed ({result.scope!r}-only "
                     "analysis)")
    else:
        natural = ", ".join(f"{f:.2f}" for f in result.natural_frequencies_hz[:8])
        lines.append(f"natural frequencies at rest, undamped (Hz): {natural}")
    lo, hi = (result.unbalance_response["frequency_hz"][i] for i in (0, -1))
    detail = result.extras.get("critical_speeds", [])
    if detail:
        crit = ", ".join(f"{c['speed_hz']:.2f} Hz ({c['speed_rpm']:.0f} rpm, log dec "
                         f"{c['log_dec']:.3f}" + _amplification(c)
                         + (f", at support resonance {c['support_resonance']}"
                            if c.get("support_resonance") else "") + ")" for c in detail)
    else:
        crit = "none"
    lines.append(f"forward critical speeds in {lo:g}-{hi:g} Hz: {crit}")
    for name, peak in result.bearing_forces["peak_n"].items():
        at = result.bearing_forces["peak_frequency_hz"][name]
        lines.append(f"bearing {name}: peak force {peak:.4g} N at {at:.2f} Hz")
    for warning in result.extras.get("warnings", []):
        lines.append(f"warning: {warning}")
    if result.checks:
        failed = [c["name"] for c in result.checks if not c["passed"]]
        lines.append(f"checks: {len(result.checks) - len(failed)} of {len(result.checks)} passed"
                     + (f"; failed: {'; '.join(failed)}" if failed else ""))
    return "\n".join(lines)


def _amplification(critical: dict) -> str:
    """", AF 439 (modal)" or ", AF 1.9 (half power), critically damped"; "" when the result
    file has no AF (written before the per-critical AF)."""
    af = critical.get("amplification_factor")
    if af is None:
        return ""
    method = "half power" if critical.get("af_method") == "half_power" else "modal"
    return f", AF {af:.3g} ({method})" + (", critically damped"
                                         if critical.get("critically_damped") else "")
