"""Rendering a report's sections as one self-contained HTML page and as markdown.

A report is a title, a header line and a list of :class:`Section`; the same sections give
``report.html`` (figures and GIFs as base64 data URIs, inline CSS, so it can be mailed or archived
without its folder) and ``summary.md`` (tables and text, no images).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass

_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px;color:#222}
@media (max-width:700px){body{margin:.6em}}
.scroll{overflow-x:auto;max-width:100%}td{white-space:nowrap}
table{border-collapse:collapse;font-size:13px;margin:.5em 0}th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}img{max-width:100%}
p,li,figcaption,code{overflow-wrap:anywhere}
figure{display:inline-block;margin:.5em;max-width:100%}figcaption{font-size:13px}
figure.thumb{width:240px}figure.thumb img{width:100%}code{background:#f4f4f4;padding:1px 4px}li{margin:.3em 0}"""

Table = tuple[Sequence[str], Sequence[Sequence[str]]]


@dataclass(frozen=True)
class Figure:
    """An image as a data URI, with its alt text (and a caption for animations); ``thumb`` shows it small."""

    uri: str
    alt: str
    caption: str = ""
    thumb: bool = False


@dataclass(frozen=True)
class Section:
    """A titled part of a report: paragraphs, an optional bullet list, tables and figures, in that order."""

    title: str
    paragraphs: tuple[str, ...] = ()
    bullets: tuple[str, ...] = ()
    tables: tuple[Table, ...] = ()
    figures: tuple[Figure, ...] = ()
    in_markdown: bool = True
    empty: str = ""
    """Said instead when the section has nothing else (e.g. 'No DAgger rounds in this run.')."""
    extra: tuple[str, ...] = ()
    """Paragraphs after the tables and figures."""
    bullets_in_html: bool = True
    """False: the bullets go to markdown only (they repeat the figures' captions, which the page shows)."""


def data_uri(data: bytes, kind: str) -> str:
    """An image's bytes as a ``data:image/<kind>;base64,...`` URI (``kind``: png, gif), so the page is one file."""
    return f"data:image/{kind};base64," + base64.b64encode(data).decode("ascii")


def gif(data: bytes, stem: str) -> Figure:
    caption = stem.replace("_best", " (best)").replace("_worst", " (worst)")
    return Figure(data_uri(data, "gif"), stem, caption)


def html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<div class='scroll'><table><tr>{head}</tr>{body}</table></div>"


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), line(["---"] * len(header)), *(line(r) for r in rows)])


def _html_section(s: Section) -> list[str]:
    esc = html.escape
    out = [f"<h2>{esc(s.title)}</h2>", *(f"<p>{esc(p)}</p>" for p in s.paragraphs)]
    if s.bullets and s.bullets_in_html:
        out.append("<ul>" + "".join(f"<li>{esc(t)}</li>" for t in s.bullets) + "</ul>")
    out += [html_table(*t) for t in s.tables]
    for f in s.figures:
        img = f"<img alt='{esc(f.alt)}' src='{f.uri}'>"
        cls = " class='thumb'" if f.thumb else ""
        out.append(
            f"<figure{cls}>{img}<figcaption>{esc(f.caption)}</figcaption></figure>" if f.caption else img
        )
    if not (s.bullets or s.tables or s.figures) and s.empty:
        out.append(f"<p>{esc(s.empty)}</p>")
    out += [f"<p>{esc(p)}</p>" for p in s.extra]
    return out


def page(title: str, header: str, command: str, sections: Sequence[Section]) -> str:
    esc = html.escape
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{esc(title)}</title>"
        f"<style>{_CSS}</style></head><body><h1>{esc(title)}</h1>",
        f"<p>{esc(header)}" + (f"<br><code>{esc(command)}</code>" if command else "") + "</p>",
    ]
    for s in sections:
        parts += _html_section(s)
    return "\n".join(parts) + "\n</body></html>\n"


def markdown(title: str, sections: Sequence[Section]) -> str:
    md = [f"# {title}", ""]
    for s in sections:
        if not s.in_markdown:
            continue
        md += [f"## {s.title}", ""]
        md += [p + "\n" for p in s.paragraphs]
        md += [f"- {t}" for t in s.bullets] + ([""] if s.bullets else [])
        for t in s.tables:
            md += [md_table(*t), ""]
        if not (s.bullets or s.tables or s.figures) and s.empty:
            md += [s.empty, ""]
        md += [p + "\n" for p in s.extra]
    return "\n".join(md)
