"""Plain-text tables for the terminal (no plotting here)."""
from __future__ import annotations

# |zeta| below this is eigen-solution rounding, not damping: the FEM eigen-solvers (QZ on
# the first-order form, backward error ~eps ||A||) and the TMM Aberth corrector (relative
# correction ~1e-13) leave |Re s| / |s| at most ~1e-12 on the bundled models (largest seen:
# 2e-12, xv15_config1 'mbc' at 458 rpm), and no physical damping ratio is this small.
ZETA_RESOLUTION = 1e-9


def format_zeta(zeta: float, width: int = 10, decimals: int = 6) -> str:
    """A damping ratio for a table: exactly 0 below ZETA_RESOLUTION (no '-0.000000' from a
    Re s of +1e-15); values too small for fixed point but above the resolution in
    e-notation, so a real (even tiny) negative damping keeps its sign."""
    if abs(zeta) < ZETA_RESOLUTION:
        return f"{0.0:{width}.{decimals}f}"
    if abs(zeta) < 0.5 * 10.0 ** -decimals:
        return f"{zeta:{width}.2e}"
    return f"{zeta:{width}.{decimals}f}"


def modes_table(result, freq_unit="Hz", diagnostics=True) -> str:
    """A readable table of a ModalResult: frequency (in ``freq_unit``: Hz, rpm or rad/s,
    common.units.FREQ_UNITS), |s| (rad/s), damping ratio; then the diagnostics lines
    (diagnostics=False: without them, for a caller that prints them after more lines)."""
    from rotortrain.common.units import from_hz

    lines = [f"{result.model}: {len(result.modes)} modes, solver {result.solver}, "
             f"rpm {result.rpm:g}",
             f"{'#':>4}  {f'f [{freq_unit}]':>14}  {'omega [rad/s]':>14}  {'zeta [-]':>10}  "
             f"{'Re s [1/s]':>12}  note"]
    for m in result.modes:
        note = "rigid body" if m.rigid_body else ""
        if not m.rigid_body and m.frequency_hz == 0.0:
            note = "overdamped (real root)" if m.eigenvalue.real < 0 else "zero frequency"
        lines.append(f"{m.index:>4}  {from_hz(m.frequency_hz, freq_unit):14.6f}  "
                     f"{m.omega_rad_s:14.6f}  "
                     f"{format_zeta(m.damping_ratio)}  {m.eigenvalue.real + 0.0:12.5g}  {note}")
    if diagnostics:
        from rotortrain.textout import diagnostics_lines

        lines += diagnostics_lines(result.diagnostics)
    return "\n".join(lines)
