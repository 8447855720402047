"""The main job (`make reproduce`): the seed's tables, published beside computed."""
from __future__ import annotations

from pathlib import Path

from rotortrain.common import RotortrainError
from rotortrain.compare import compare, table_variants
from rotortrain.published import LUMPED_TABLES, ROTOR_TABLES, TABLE_13


def comparisons():
    """Every reproducible seed table, in the seed's order, with the rotor tables' findings
    (rotortrain.xv15_report: fit or prediction)."""
    from rotortrain.xv15_report import annotate

    tables = sorted(LUMPED_TABLES + ROTOR_TABLES, key=lambda t: int(t.table.split()[1]))
    out = []
    for t in tables:
        c = compare(t, table_variants(t))
        c.findings = annotate(c)
        out.append(c)
    return out


def identification_text() -> str:
    """Re-run the Table 13 identification from a neutral start and show it beside the
    values shipped in the bundled xv15 models."""
    import rotortrain
    from rotortrain.common import get_parameter
    from rotortrain.xv15 import identify_xv15_rotor

    result = identify_xv15_rotor()
    shipped = rotortrain.load("xv15_config2")
    lines = ["Equivalent rigid blade of xv15_config2 / xv15_config1, identified from Table 13 "
             "(rotortrain.identify; k_xi = 2.4318e6 N m/rad fixed):", result.table(),
             "shipped in the bundled models (7 significant digits):"]
    for name in result.values:
        lines.append(f"  r1.{name} = {get_parameter(shipped, 'r1.' + name):.7g}")
    return "\n".join(lines)


def realisable_text() -> tuple[str, str]:
    """The physically constrained (eq. 31-34, e_r >= 0) Table 13 identification beside the
    free one, with both blades' Table 17 prediction: the text and its index finding."""
    from rotortrain.xv15 import realisable_report

    return realisable_report()


def _table_finding(c) -> str:
    """Largest relative difference per solver row family, and the best documented variant."""
    families = {}
    for label in c.computed:
        family = label.split(": ", 1)[-1] if c.published.rpm is not None else label
        families.setdefault(family, []).append(c.max_rel_diff(label))
    parts = [f"{name} {max(v):.1e}" for name, v in families.items()]
    best = min(families, key=lambda k: max(families[k]))
    what = ("Fit residual (largest relative difference from the fitted rows)"
            if c.published is TABLE_13 else "Largest relative difference")
    sentences = c.findings[:1] + [f"{what}: {'; '.join(parts)} (the printed digits allow "
                                  f"{c.published.tolerance}); closest: {best}"] + c.findings[1:]
    return " ".join(s.rstrip(".") + "." for s in sentences)


def _seed_position(reference: str) -> float:
    """Where a table or figure sits in the seed (tables between the figures around them)."""
    tables = {"6": 11.5, "8": 14.5, "9": 16.5, "12": 16.7, "13": 16.8, "16": 35.5,
              "17": 35.6}
    words = reference.replace(":", " ").replace(",", " ").split()
    if words[0] == "Table":
        return tables[words[1]]
    if words[0] in ("Fig.", "Figs."):
        return float(words[1].split("-")[0].rstrip("ab"))
    return 49.0 + (0.5 if "6.1" in reference else 0.0)     # section 6 and 6.1


def reproduce(out=None, figures=True) -> str:
    """Compute every reproducible seed table; return the text report. With ``out``, also write
    every table as Markdown and CSV, every figure as PNG, and index.md in the seed's order."""
    if out is not None:                # a bad --out fails at once, before minutes of work
        outdir = Path(out)
        try:
            (outdir / "figures").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RotortrainError(f"--out {out}: cannot create the directory "
                                  f"({exc.strerror})") from None
    cmps = comparisons()
    ident = identification_text()
    realisable, realisable_finding = realisable_text()
    text = "\n\n".join([c.to_text() for c in cmps] + [ident, realisable])
    if out is None:
        return text
    from rotortrain import table9

    entries = []
    for c in cmps:
        stem = c.published.table.lower().replace(" ", "")
        (outdir / f"{stem}.md").write_text(c.to_markdown())
        (outdir / f"{stem}.csv").write_text(c.to_csv())
        entries.append((c.published.table,
                        f"[{c.published.table}]({stem}.md) ([csv]({stem}.csv)): "
                        f"{c.published.caption}. {_table_finding(c)}"))
    (outdir / "table9.md").write_text(table9.markdown())
    (outdir / "table9.csv").write_text(table9.csv_text())
    entries.append(("Table 9", "[Table 9](table9.md) ([csv](table9.csv)): its structure for "
                               "the Table 7 blade, FEM and TMM (the seed's XV-15 blade data "
                               "are missing)."))
    (outdir / "identification.txt").write_text(ident + "\n")
    entries.append(("Table 13", "[identification.txt](identification.txt): the equivalent "
                                "rigid blade fitted to Table 13 (re-run from a neutral start)."))
    (outdir / "realisable.txt").write_text(realisable + "\n")
    entries.append(("Table 13", f"[realisable.txt](realisable.txt): {realisable_finding}."))
    if figures:
        from rotortrain.report_figures import all_figures

        for ref, name, finding in all_figures(outdir / "figures"):
            entries.append((ref, f"[{ref}](figures/{name}): {finding}."))
        from rotortrain import oei

        ref = "Section 6.1: one engine inoperative, configuration 1 vs 2 (issue 15)"
        entries.append((ref, f"[{ref}](figures/sec_oei.png) ([table](oei.md), [csv](oei.csv)): "
                             f"{oei.write(outdir)}."))
    entries.sort(key=lambda e: _seed_position(e[0]))
    title = "rotortrain: reproduction of the seed's tables and figures"
    intro = ("Generated by `rotortrain reproduce --out DIR` (`make reproduce`). Each line: the "
             "item, then one finding computed from it. Published values sit beside ours in "
             "every table; where the seed cannot be reproduced from its text, the table's notes "
             "say why.")
    index = [f"# {title}", "", intro, ""]
    index += [f"- {line}" for _, line in entries]
    (outdir / "index.md").write_text("\n".join(index) + "\n")
    from rotortrain.report_html import write_html

    write_html(outdir, title, intro, entries)       # the same items, self-contained
    return text + f"\n\nwrote {len(entries)} items to {outdir}/ (index.md, index.html)"
