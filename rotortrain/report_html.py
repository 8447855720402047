"""``index.html`` of the reproduction report: one self-contained page beside ``index.md``.

Each item of the index (a table, a figure, a text file) appears in the seed's order with
its finding; its content is inlined: the Markdown tables as HTML tables, the text files as
preformatted text and the PNG figures embedded as base64 ``data:`` URIs, so the single file
opens in a browser without the files beside it (the CSV links still point to them).
"""
from __future__ import annotations

import base64
import html
import re
from pathlib import Path

_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_CODE = re.compile(r"`([^`]+)`")
_STYLE = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}"
          "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;"
          "padding:2px 6px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
          "img{max-width:100%}pre{background:#f6f6f6;padding:0.5em;overflow-x:auto}"
          "section{border-top:1px solid #ddd;margin-top:1.5em}")


def inline(text: str) -> str:
    """Markdown inline text (links, `code`) as HTML, everything else escaped."""
    out, last = [], 0
    for m in _LINK.finditer(text):
        out.append(_code(text[last:m.start()]))
        out.append(f'<a href="{html.escape(m.group(2))}">{_code(m.group(1))}</a>')
        last = m.end()
    out.append(_code(text[last:]))
    return "".join(out)


def _code(text):
    return _CODE.sub(lambda m: f"<code>{m.group(1)}</code>", html.escape(text, quote=False))


def markdown_html(md: str) -> str:
    """The Markdown subset of the report's tables (### headings, pipe tables, - lists,
    paragraphs) as HTML."""
    out, rows, items = [], [], []

    def flush():
        if rows:
            head, body = rows[0], rows[1:]
            out.append("<table><tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>"
                                 for r in body) + "</table>")
            rows.clear()
        if items:
            out.append("<ul>" + "".join(f"<li>{inline(i)}</li>" for i in items) + "</ul>")
            items.clear()

    for line in md.splitlines():
        s = line.strip()
        if s.startswith("|") and s.endswith("|"):
            cells = [c.strip() for c in s[1:-1].split("|")]
            if not all(re.fullmatch(r":?-+:?", c) for c in cells):
                rows.append(cells)
            continue
        if s.startswith("- "):
            if rows:
                flush()
            items.append(s[2:])
            continue
        flush()
        heading = re.match(r"(#{1,6})\s+(.*)", s)
        if heading:
            n = min(len(heading.group(1)) + 1, 6)
            out.append(f"<h{n}>{inline(heading.group(2))}</h{n}>")
        elif s:
            out.append(f"<p>{inline(s)}</p>")
    flush()
    return "\n".join(out)


def _content(outdir: Path, target: str) -> str:
    path = outdir / target
    if not path.is_file():
        return ""
    suffix = path.suffix.lower()
    if suffix == ".png":
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<img alt="{html.escape(target)}" src="data:image/png;base64,{data}">'
    if suffix == ".md":
        return markdown_html(path.read_text(encoding="utf-8"))
    if suffix == ".txt":
        return f"<pre>{html.escape(path.read_text(encoding='utf-8'))}</pre>"
    return ""                           # .csv: linked, not inlined


def write_html(outdir, title, intro, entries) -> Path:
    """Write ``outdir/index.html``: ``entries`` are (reference, Markdown line) in order;
    every .md, .txt and .png the line links to is inlined. Returns the path."""
    outdir = Path(outdir)
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>", f"<p>{inline(intro)}</p>"]
    for ref, line in entries:
        parts.append(f"<section><h2>{html.escape(ref)}</h2><p>{inline(line)}</p>")
        for _, target in _LINK.findall(line):
            parts.append(_content(outdir, target))
        parts.append("</section>")
    parts.append("</body></html>\n")
    path = outdir / "index.html"
    path.write_text("\n".join(p for p in parts if p), encoding="utf-8")
    return path
