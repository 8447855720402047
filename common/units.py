"""Values with units in model files, converted to SI at the boundary, and frequency units
for output.

A model value may be a number (SI, the unit of ``SI_UNITS``) or a string holding a number
and a unit, ``"12.5 lbf*ft*s^2"``, converted to SI here with the optional package pint
(``pip install 'rotortrain[units]'``). What is refused, each naming the element and the
field (``ModelError``): a string in a field without a unit (gear ``ratio``, tooth counts,
``blades``); pint missing; text that is not one number followed by a unit (at most
``MAX_UNIT_TEXT`` characters, names, ``*``, ``/``, ``^`` or ``**`` with a whole exponent of at
most two digits, parentheses; never evaluated as an expression); a unit pint does not know;
a unit of the wrong dimension (a stiffness in kg*m^2). Angles are radians: pint treats
``rad`` as dimensionless, so ``N*m`` is accepted for a stiffness in N m/rad, and ``N*m/deg``
is converted by 180/pi.
"""
from __future__ import annotations

import functools
import math
import re

# every dimensional field of schema 1: its SI unit (pint syntax) and how it is printed
SI_UNITS = {
    "inertia": ("kg*m^2", "kg m^2"),              # disk
    "stiffness": ("N*m/rad", "N m/rad"),          # shaft
    "damping": ("N*m*s/rad", "N m s/rad"),        # disk (to ground) and shaft
    "mesh_stiffness": ("N*m/rad", "N m/rad"),     # elastic gear, referred to between[0]
    "mesh_damping": ("N*m*s/rad", "N m s/rad"),   # elastic gear, referred to between[0]
    "root_radius": ("m", "m"),                    # rotor
    "lag_spring": ("N*m/rad", "N m/rad"),         # rotor, per blade
    "lag_damper": ("N*m*s/rad", "N m s/rad"),     # rotor, per blade
    "span": ("m", "m"),                           # rotor segment, radii from the axis
    "mass": ("kg/m", "kg/m"),                     # rotor segment, mass per unit length
    "lag_stiffness": ("N*m^2", "N m^2"),          # rotor segment, EI
    "J_xixi": ("kg*m^2", "kg m^2"),               # rotor rigid_blade
    "J_xipsi": ("kg*m^2", "kg m^2"),
    "J_psipsi": ("kg*m^2", "kg m^2"),
    "S_xi": ("kg*m", "kg m"),
}
MAX_UNIT_TEXT = 100
_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NAME = r"[A-Za-z_\u00b0\u00b5\u03bc\u03a9][A-Za-z0-9_\u00b0\u00b5\u03bc\u03a9]*"
_POWER = r"(?:\s*(?:\^|\*\*)\s*[+-]?\d{1,2})?"
_UNIT = re.compile(rf"(?:\(\s*)*{_NAME}{_POWER}(?:\s*\))*{_POWER}"
                   rf"(?:\s*(?:[*/\u00b7]\s*|\s+)(?:\(\s*)*{_NAME}{_POWER}(?:\s*\))*{_POWER})*")
_VALUE = re.compile(rf"\s*({_NUMBER})\s*(.*?)\s*")
PINT_HINT = "pip install 'rotortrain[units]' (pint)"


class UnitError(ValueError):
    """A unit string that cannot be converted; the schema adds the element and field."""


@functools.lru_cache(maxsize=1)
def _registry():
    try:
        import pint
    except ImportError:
        return None
    return pint.UnitRegistry()


def to_si(text: str, field: str) -> float:
    """The SI value of ``text`` (a number and a unit) for ``field`` (a key of SI_UNITS)."""
    if field not in SI_UNITS:
        raise UnitError("takes a plain number (it has no unit), not a string")
    si, shown = SI_UNITS[field]
    if len(text) > MAX_UNIT_TEXT:
        raise UnitError(f"a value with a unit is at most {MAX_UNIT_TEXT} characters "
                        f"(got {len(text)})")
    match = _VALUE.fullmatch(text)
    if match is None:
        raise UnitError(f"must be a number, or a string of a number and a unit such as "
                        f"\"1.5 {si}\" (got {text!r})")
    number, unit = match.groups()
    if not unit:
        raise UnitError(f"the string {text!r} has no unit: give a plain number for SI "
                        f"({shown}) or a number and a unit")
    if _UNIT.fullmatch(unit) is None or unit.count("(") != unit.count(")"):
        raise UnitError(f"cannot read the unit {unit!r} (names joined by *, / or spaces, "
                        "powers ^N)")
    ureg = _registry()
    if ureg is None:
        raise UnitError(f"{text!r} has a unit, which needs the optional package pint: "
                        f"{PINT_HINT}; or give the value in SI as a number ({shown})")
    try:
        parsed = ureg.parse_units(unit.replace("\u00b7", "*"))
    except Exception as exc:            # noqa: BLE001 - pint's many parse errors
        raise UnitError(f"unknown unit {unit!r} ({type(exc).__name__}: {exc})"[:300]) from None
    target = ureg.parse_units(si)
    if parsed.dimensionality != target.dimensionality:
        raise UnitError(f"{text!r} has the wrong dimension: {parsed.dimensionality} is not "
                        f"{target.dimensionality} ({shown})")
    try:
        value = ureg.Quantity(float(number), parsed).to(target).magnitude
    except (OverflowError, ZeroDivisionError) as exc:
        raise UnitError(f"{text!r} cannot be converted to {shown}: {exc}") from None
    return float(value) if math.isfinite(value) else math.inf


# ---------------------------------------------------------------- frequencies in output
FREQ_UNITS = {"Hz": 1.0, "rpm": 60.0, "rad/s": 2.0 * math.pi}    # value per Hz


def from_hz(f_hz, unit: str = "Hz"):
    """A frequency in Hz (a float or an array) in ``unit`` ('Hz', 'rpm' or 'rad/s')."""
    return f_hz * FREQ_UNITS[unit]


def with_frequency_unit(data: dict, unit: str) -> dict:
    """A result's JSON dict with ``frequency_unit`` and each mode's ``frequency`` in that
    unit added (``frequency_hz`` and every other key unchanged)."""
    data["frequency_unit"] = unit
    for mode in data.get("modes", ()):
        mode["frequency"] = from_hz(mode["frequency_hz"], unit)
    return data
