"""Seed Table 9's structure (articulated / hingeless x 0, 458, 565 rpm x three lag modes,
TMM and FEM) for the Table 7 blade: the XV-15 blade data behind the seed's numbers are not
in the seed, so the published values are shown for reference only."""
from __future__ import annotations

import math

import rotortrain
from rotortrain.common.blade import rpm_to_rad_s

PUBLISHED = {  # seed Table 9 (XV-15 blade, Hz): (rpm, rotor, method) -> f1, f2, f3
    (0, "Articulated", "TMM"): (0.0, 61.2676, 153.9272),
    (0, "Articulated", "FEM"): (0.0, 61.2677, 153.9312),
    (0, "Hingeless", "TMM"): (16.8468, 90.2789, 208.3165),
    (0, "Hingeless", "FEM"): (16.8469, 90.2795, 208.3223),
    (565, "Articulated", "TMM"): (3.7084, 63.8058, 156.6721),
    (565, "Articulated", "FEM"): (3.6825, 63.7783, 156.6842),
    (565, "Hingeless", "TMM"): (17.6077, 92.5644, 210.6676),
    (565, "Hingeless", "FEM"): (17.5836, 92.5416, 210.6897),
    (458, "Articulated", "TMM"): (3.0005, 62.9468, 155.7364),
    (458, "Articulated", "FEM"): (2.9845, 62.9288, 155.7444),
    (458, "Hingeless", "TMM"): (17.3357, 91.7728, 209.8796),
    (458, "Hingeless", "FEM"): (17.3357, 91.7728, 209.8796),
}
MODELS = {"Articulated": "table7_blade_hinged", "Hingeless": "table7_blade_hingeless"}


def rows():
    """[(rpm, rotor, method, (f1, f2, f3) Hz)] computed for the Table 7 blade."""
    out = []
    for rpm in (0, 565, 458):
        for rotor, name in MODELS.items():
            blade = rotortrain.load(name).rotors[0]
            om = rpm_to_rad_s(rpm)
            fem = rotortrain.fem.beam.blade_lag_frequencies(blade, om, count=3)
            out.append((rpm, rotor, "FEM", tuple(fem / (2 * math.pi))))
            try:
                from rotortrain.tmm.blade import blade_lag_frequencies as tmm_blade

                tmm = tmm_blade(blade, om, count=3)
                out.append((rpm, rotor, "TMM", tuple(tmm / (2 * math.pi))))
            except ImportError:
                pass
    return out


def markdown() -> str:
    lines = ["### Table 9 (structure): lag frequencies of a blade alone (Hz)", "",
             "The seed's values are for the XV-15 blade, whose data (seed Fig. 4) are not in "
             "the seed; ours are for the Table 7 blade (models `table7_blade_hinged`, a free "
             "lag hinge at 0.4 m, and `table7_blade_hingeless`, clamped there). Only FEM vs "
             "TMM is a like-for-like comparison.", "",
             "| rpm | rotor | method | f1 | f2 | f3 | seed (XV-15 blade) f1 | f2 | f3 |",
             "|---|---|---|---|---|---|---|---|---|"]
    computed = rows()
    for rpm, rotor, method, f in computed:
        pub = PUBLISHED.get((rpm, rotor, method), (None,) * 3)
        cells = [f"{v:.4f}" for v in f] + ["-" if v is None else f"{v:.4f}" for v in pub]
        lines.append(f"| {rpm} | {rotor} | {method} | " + " | ".join(cells) + " |")
    fem = {(r, ro): f for r, ro, m, f in computed if m == "FEM"}
    tmm = {(r, ro): f for r, ro, m, f in computed if m == "TMM"}
    if tmm:
        worst = max(abs(a - b) / b for k in tmm for a, b in zip(tmm[k], fem[k])
                    if b > 1e-6 * max(fem[k]))
        lines += ["", f"Largest FEM-TMM relative difference: {worst:.1e}."]
    else:
        lines += ["", "TMM column not shown: the TMM flexible blade is not available."]
    return "\n".join(lines) + "\n"


def csv_text() -> str:
    """The same rows as CSV: rpm, rotor, method, f1-f3 (Hz, Table 7 blade), seed f1-f3."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["rpm", "rotor", "method", "f1_hz", "f2_hz", "f3_hz", "seed_xv15_f1_hz",
                "seed_xv15_f2_hz", "seed_xv15_f3_hz"])
    for rpm, rotor, method, f in rows():
        pub = PUBLISHED.get((rpm, rotor, method), ("",) * 3)
        w.writerow([rpm, rotor, method] + [repr(float(v)) for v in f] + list(pub))
    return buf.getvalue()
