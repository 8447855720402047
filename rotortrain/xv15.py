"""The XV-15-class rotor of the bundled models: an equivalent rigid blade identified from
seed Table 13 (configuration 2, rigid-blade FEM rows at 565 and 458 rpm)."""
from __future__ import annotations

import numpy as np

import rotortrain
from rotortrain.identify import Identification, Measured, Unknown, identify
from rotortrain.published import TABLE_13

LAG_SPRING = 2.4318e6      # N m/rad, held fixed (seed Fig. 14 value)
ROTORS = ("r1", "r2")
# A neutral start (not the answer): a heavy blade with a strong lag/hub coupling.
START = {"J_psipsi": 2000.0, "J_xixi": 600.0, "coupling": 0.9, "S_xi": 500.0}


def table13_measurements() -> list[Measured]:
    """The 8 rigid-blade frequencies of Table 13 with their elastic mode numbers (1, 2, 3, 5)."""
    out = []
    for label, values in TABLE_13.rows.items():
        if "Rigid Blade" in label:
            rpm = TABLE_13.speed(label)
            out += [Measured(rpm, mode, f) for mode, f in zip(TABLE_13.mode_indices(), values)]
    return out


def blade_unknowns(start=START) -> list[Unknown]:
    """J_psipsi, J_xixi (kg m^2), coupling = J_xipsi / sqrt(J_xixi J_psipsi) and S_xi (kg m),
    each the same on both rotors. Only e_r S_xi enters a rigid blade; e_r is the model's."""
    return [Unknown(name, tuple(f"{r}.{name}" for r in ROTORS), value,
                    "logit" if name == "coupling" else "log")
            for name, value in start.items()]


def identify_xv15_rotor(start=START) -> Identification:
    """Re-run the identification on the bundled configuration-2 model (FEM, collective)."""
    model = rotortrain.load("xv15_config2")
    return identify(model, table13_measurements(), blade_unknowns(start))


# --- the physically realisable blade (eq. 31-34) -------------------------------------------
# With the blade's mass per length m(r) >= 0 outboard of a hinge at e_r >= 0 and
# M_b = int m dr, eq. 31-34 give J_xipsi = J_xixi + e_r S_xi, J_psipsi = J_xixi + 2 e_r S_xi
# + e_r^2 M_b, and Cauchy-Schwarz S_xi^2 <= M_b J_xixi. Only e_r S_xi and e_r^2 M_b enter the
# rigid blade, so three numbers are identifiable: J_xixi, e_r S_xi and
# rho = S_xi / sqrt(M_b J_xixi) in (0, 1] (1: all the mass at one radius; 0: at the hinge).
# e_r is then a convention (the model's root_radius); M_b and S_xi are reported at it.
REALISABLE_START = {"J_xixi": 600.0, "e_S_xi": 500.0, "rho": 0.5}    # neutral, not the answer
BLADE_KEYS = ("J_xixi", "J_xipsi", "J_psipsi", "S_xi")                  # [rotor.rigid_blade]


def rotor_parameters(blade) -> dict:
    """Both rotors' rigid-blade keys (ROTOR.J_xixi, ...) set to ``blade``'s values."""
    return {f"{r}.{k}": blade[k] for r in ROTORS for k in BLADE_KEYS}


def realisable_blade(J_xixi, e_S_xi, rho, e_r) -> dict:
    """The rigid blade of eq. 31-34 for J_xixi (kg m^2), e_r S_xi (kg m^2) and
    rho = S_xi / sqrt(M_b J_xixi) at hinge offset e_r > 0 (m): J_xixi, J_xipsi, J_psipsi
    (kg m^2), S_xi (kg m) and the blade mass M_b (kg)."""
    e2_M = e_S_xi ** 2 / (rho ** 2 * J_xixi)              # e_r^2 M_b
    return {"J_xixi": J_xixi, "J_xipsi": J_xixi + e_S_xi,
            "J_psipsi": J_xixi + 2.0 * e_S_xi + e2_M, "S_xi": e_S_xi / e_r,
            "M_b": e2_M / e_r ** 2}


def realisability(J_xixi, J_xipsi, J_psipsi, S_xi, e_r) -> dict:
    """The eq. 31-34 conditions a rigid blade must meet to be a mass distribution outboard of
    a hinge at e_r: name -> (left side, right side, holds). The identities are checked to
    1e-6 relative (the 7 significant digits the models ship)."""
    e2_M = J_psipsi - 2.0 * J_xipsi + J_xixi               # = int m e_r^2 dr (eq. 31-33)
    e_S = J_xipsi - J_xixi                                 # = e_r S_xi (eq. 32 - 31)
    tol = 1e-6 * J_xipsi
    return {
        "J_psipsi >= J_xixi": (J_psipsi, J_xixi, J_psipsi >= J_xixi),
        "J_xipsi >= J_xixi": (J_xipsi, J_xixi, J_xipsi >= J_xixi),
        "J_xipsi - J_xixi = e_r S_xi": (e_S, e_r * S_xi, abs(e_S - e_r * S_xi) <= tol),
        "J_psipsi - 2 J_xipsi + J_xixi = e_r^2 M_b >= 0": (e2_M, 0.0, e2_M >= 0.0),
        "J_xipsi^2 <= J_xixi J_psipsi": (J_xipsi ** 2, J_xixi * J_psipsi,
                                         J_xipsi ** 2 <= J_xixi * J_psipsi),
        "min(e_r, S_xi, J_xixi) >= 0": (min(e_r, S_xi, J_xixi), 0.0,
                                        e_r >= 0 and S_xi > 0 and J_xixi > 0),
    }


def realisable_unknowns(start=REALISABLE_START) -> list[Unknown]:
    """J_xixi, e_S_xi (log) and rho (logit): abstract unknowns for realisable_mapping."""
    return [Unknown(name, (), value, "logit" if name == "rho" else "log")
            for name, value in start.items()]


def realisable_mapping(e_r):
    """{J_xixi, e_S_xi, rho} -> the rigid-blade keys of both rotors (identify's mapping)."""
    def mapping(values):
        return rotor_parameters(realisable_blade(values["J_xixi"], values["e_S_xi"],
                                                 values["rho"], e_r))
    return mapping


def identify_xv15_realisable(start=REALISABLE_START) -> Identification:
    """The Table 13 identification restricted to physically realisable blades (eq. 31-34 with
    e_r >= 0): 3 unknowns, the same 8 frequencies, k_xi and e_r = root_radius as shipped."""
    from rotortrain.common import get_parameter

    model = rotortrain.load("xv15_config2")
    e_r = get_parameter(model, "r1.root_radius")
    return identify(model, table13_measurements(), realisable_unknowns(start),
                    mapping=realisable_mapping(e_r))


def _config1_with(blade) -> object:
    """xv15_config1 with both rotors' rigid blade set to ``blade`` (J_xixi, ... keys)."""
    from rotortrain.common import with_parameters

    return with_parameters(rotortrain.load("xv15_config1"), rotor_parameters(blade))


def realisable_summary(result=None) -> dict:
    """Every number of the realisable-blade finding, computed: the shipped free blade's
    realisability, the constrained fit (``result``, default identify_xv15_realisable()) and
    both blades' Table 13 fit and Table 17 prediction (FEM, elastic modes as tabulated)."""
    from rotortrain.common import get_parameter
    from rotortrain.identify import predict
    from rotortrain.published import TABLE_17

    result = result or identify_xv15_realisable()
    shipped = rotortrain.load("xv15_config2")
    e_r = get_parameter(shipped, "r1.root_radius")
    free = {k: get_parameter(shipped, f"r1.{k}") for k in BLADE_KEYS}
    v = result.values
    blade = realisable_blade(v["J_xixi"], v["e_S_xi"], v["rho"], e_r)
    measured = result.measured
    published = np.array([m.frequency_hz for m in measured])
    t17 = [Measured(TABLE_17.speed(label), mode, f) for label, values in TABLE_17.rows.items()
           if "Rigid Blade" in label for mode, f in zip(TABLE_17.mode_indices(), values)]
    return {
        "e_r": e_r, "free": free, "blade": blade, "result": result,
        "free_checks": realisability(**free, e_r=e_r),
        "blade_checks": realisability(*(blade[k] for k in BLADE_KEYS), e_r=e_r),
        "table13": measured, "table13_free": predict(shipped, measured),
        "table13_blade": result.fitted_hz, "table13_published": published,
        "table17": t17, "table17_published": np.array([m.frequency_hz for m in t17]),
        "table17_free": predict(rotortrain.load("xv15_config1"), t17),
        "table17_blade": predict(_config1_with(blade), t17),
    }


def _speed_shift(measured, f):
    """f(565 rpm) - f(458 rpm) per mode (Hz), in the order of the 565 rpm entries."""
    by = {(m.rpm, m.mode): x for m, x in zip(measured, f)}
    return [by[(565.0, m.mode)] - by[(458.0, m.mode)] for m in measured if m.rpm == 565.0]


def _mean_misfit(measured, published, f):
    """max |f - (seed(565) + seed(458)) / 2| over the entries (Hz)."""
    mean = {}
    for m, p in zip(measured, published):
        mean.setdefault(m.mode, []).append(p)
    return max(abs(x - np.mean(mean[m.mode])) for m, x in zip(measured, f))


def _frequency_rows(table, measured, published, free, blade) -> list[str]:
    """Header and one line per frequency (Hz): seed, free blade, realisable blade, and the
    realisable blade's difference from the seed."""
    rows = [f"{table:>10} {'rpm':>5} {'mode':>4} {'seed':>9} {'free':>9} "
            f"{'realis.':>9} {'realis.-seed':>13}"]
    for m, p, a, b in zip(measured, published, free, blade):
        rows.append(f"{'':>10} {m.rpm:5g} {m.mode:4d} {p:9.4f} {a:9.4f} {b:9.4f} {b - p:+13.4f}")
    return rows


def realisable_report(summary=None) -> tuple[str, str]:
    """The report text of the physically constrained identification and its one-line
    finding (for the reproduce index)."""
    s = summary or realisable_summary()
    free, blade, e_r, res = s["free"], s["blade"], s["e_r"], s["result"]
    lines = ["Is the Table 13 rigid blade physically realisable? Eq. 31-34 for a mass "
             "distribution outboard of a hinge at e_r >= 0 give J_xipsi = J_xixi + e_r S_xi, "
             "J_psipsi = J_xixi + 2 e_r S_xi + e_r^2 M_b and S_xi^2 <= M_b J_xixi.",
             f"The free blade shipped in xv15_config2 / xv15_config1 (e_r = {e_r:g} m):"]
    for name, (lhs, rhs, ok) in s["free_checks"].items():
        lines.append(f"  {name}: {lhs:.7g} vs {rhs:.7g}: {'holds' if ok else 'VIOLATED'}")
    bound = free["J_psipsi"] / 2.0
    lines.append(f"  any realisable blade has e_r S_xi < J_psipsi / 2 = {bound:.4g} kg m^2; "
                 f"the free fit needs e_r S_xi = {e_r * free['S_xi']:.4g} kg m^2")
    lines += ["Physically constrained fit to the same 8 frequencies (rotortrain.xv15."
              "identify_xv15_realisable; unknowns J_xixi, e_S_xi = e_r S_xi and rho = S_xi / "
              "sqrt(M_b J_xixi) in (0, 1); k_xi = 2.4318e6 N m/rad fixed; from a neutral "
              "start):", res.table(),
              f"  the constrained blade at e_r = {e_r:g} m (only e_r S_xi and e_r^2 M_b enter): "
              + ", ".join(f"{k} = {blade[k]:.7g}" for k in BLADE_KEYS + ("M_b",))]
    bad = [name for name, (_, _, ok) in s["blade_checks"].items() if not ok]
    lines.append("  its realisability conditions: " + ("all hold" if not bad else
                                                       "VIOLATED: " + ", ".join(bad)))
    pub = s["table13_published"]
    lines += _frequency_rows("Table 13", s["table13"], pub, s["table13_free"],
                             s["table13_blade"])
    shifts = [(name, _speed_shift(s["table13"], s[key])) for name, key in
              (("seed", "table13_published"), ("free", "table13_free"),
               ("realisable", "table13_blade"))]
    lines.append("  f(565 rpm) - f(458 rpm) [Hz]: " + "; ".join(
        f"{name} " + ", ".join(f"{d:+.4f}" for d in v) for name, v in shifts))
    mean_hz = _mean_misfit(s["table13"], pub, s["table13_blade"])
    rise, rise_b = (", ".join(f"{d * 1e3:.1f}" for d in v) for v in (shifts[0][1],
                                                                      shifts[2][1]))
    lines.append(f"  the realisable blade against the mean of the two speeds' seed values: "
                 f"max {mean_hz * 1e3:.2f} mHz")
    t17p = s["table17_published"]
    lines += _frequency_rows("Table 17", s["table17"], t17p, s["table17_free"],
                             s["table17_blade"])
    rel13 = np.max(np.abs(s["table13_blade"] / pub - 1.0))
    hz13 = np.max(np.abs(s["table13_blade"] - pub))
    free13 = np.max(np.abs(s["table13_free"] / pub - 1.0))
    hz17 = np.max(np.abs(s["table17_blade"] - t17p))
    free17 = np.max(np.abs(s["table17_free"] - t17p))
    finding = (f"the free rigid blade fitted to Table 13 is not physically realisable "
               f"(J_psipsi = {free['J_psipsi']:.4g} < J_xixi = {free['J_xixi']:.4g}; its "
               f"e_r S_xi = {e_r * free['S_xi']:.4g} exceeds the bound J_psipsi / 2 = "
               f"{bound:.4g} kg m^2 of every mass distribution); the least-squares realisable "
               f"blade (eq. 31-34, e_r >= 0) fits Table 13 only to {rel13:.1e} relative "
               f"({hz13 * 1e3:.1f} mHz; the printed digits allow 0.5 mHz; the free fit: "
               f"{free13:.1e}): it matches the mean of the two speeds to {mean_hz * 1e3:.1f} mHz "
               f"but cannot produce the seed's rise of f1-f4 from 458 to 565 rpm "
               f"({rise} mHz; realisable: {rise_b} mHz), which the free fit makes with "
               f"the centrifugal stiffening of its e_r S_xi; it predicts Table 17 to "
               f"{hz17 * 1e3:.1f} mHz (free blade {free17 * 1e3:.1f} mHz)")
    lines.append("Finding: " + finding + ".")
    return "\n".join(lines), finding
