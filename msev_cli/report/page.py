"""The report's ``index.html``: every figure and table, the runs with their configs and errors.

The page is static and self-contained (no network, no JavaScript library). A small inline script
checks, once the page has loaded, that every image decoded, and writes the result into the element
``#image-check`` (``data-total``, ``data-broken``), which the headless-browser test reads.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .. import __version__
from .tables import format_value

__all__ = ["FigureEntry", "TableEntry", "write_index", "INDEX_NAME"]

INDEX_NAME = "index.html"  # also msev_cli.report.INDEX_NAME
IMAGE_FORMATS = ("png", "svg")  # formats a browser shows in <img>, in order of preference


@dataclass
class FigureEntry:
    """A written figure: ``files`` maps a format to the file's path relative to the page."""

    name: str
    title: str
    files: dict
    source: str = ""
    case: str | None = None
    kind: str = "paper"


@dataclass
class TableEntry:
    """A written table: ``files`` are the CSV, Markdown and LaTeX paths relative to the page;
    ``frame`` is the DataFrame shown on the page."""

    name: str
    title: str
    files: list
    frame: object = None
    index: bool = True
    notes: list = field(default_factory=list)


_CSS = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1000px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #444; }
table.data { border-collapse: collapse; font-size: 0.8em; margin: 0.5em 0; }
table.data td, table.data th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
table.data th { background: #f4f4f4; }
.scroll { overflow-x: auto; }
.failed { color: #a00; } .ok { color: #070; }
pre { background: #f7f7f7; padding: 0.6em; font-size: 0.8em; overflow-x: auto; }
#image-check { font-size: 0.85em; }
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var images = document.images, broken = [];
  for (var i = 0; i < images.length; i++) {
    if (!(images[i].complete && images[i].naturalWidth > 0)) {
      broken.push(images[i].getAttribute('src'));
    }
  }
  var p = document.getElementById('image-check');
  p.setAttribute('data-total', String(images.length));
  p.setAttribute('data-broken', broken.join(' '));
  p.className = broken.length ? 'failed' : 'ok';
  p.textContent = broken.length
    ? broken.length + ' of ' + images.length + ' images did not load: ' + broken.join(', ')
    : 'All ' + images.length + ' images loaded.';
});
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _href(path) -> str:
    return _e(Path(path).as_posix())


def _links(files) -> str:
    items = files.items() if isinstance(files, dict) else ((Path(f).suffix[1:], f) for f in files)
    return " · ".join(f'<a href="{_href(f)}">{_e(kind)}</a>' for kind, f in items)


def _figure(entry) -> str:
    image = next((entry.files[f] for f in IMAGE_FORMATS if f in entry.files), None)
    img = (
        f'<img src="{_href(image)}" alt="{_e(entry.title)}" loading="eager">'
        if image is not None
        else "<p>(no image format written; see the links)</p>"
    )
    source = f" From <code>{_e(entry.source)}</code>" if entry.source else ""
    case = f", case <code>{_e(entry.case)}</code>" if entry.case else ""
    return (
        f'<figure id="{_e(entry.name)}">{img}<figcaption><b>{_e(entry.name)}</b>: '
        f"{_e(entry.title)}.{source}{case}. Files: {_links(entry.files)}</figcaption></figure>"
    )


def _table(entry) -> str:
    parts = [f'<h3 id="{_e(entry.name)}">{_e(entry.title)}</h3>']
    parts.append(f"<p>Files: {_links(entry.files)}</p>")
    parts += [f"<p>{_e(note)}</p>" for note in entry.notes]
    if entry.frame is not None and len(entry.frame):
        body = entry.frame.to_html(
            classes="data", border=0, index=entry.index, na_rep="", formatters=None,
            float_format=lambda v: format_value(v), escape=True,
        )  # fmt: skip
        parts.append(f'<div class="scroll">{body}</div>')
    return "\n".join(parts)


def _run(run) -> str:
    log = run.log
    status_class = "ok" if run.status == "complete" else "failed"
    head = (
        f'<details id="run-{_e(run.label)}"><summary><code>{_e(run.label)}</code> '
        f'<span class="{status_class}">[{_e(run.status)}]</span></summary>'
    )
    parts = [head, f"<p>Log: <code>{_e(run.path)}</code></p>"]
    if run.error:
        parts.append(f'<p class="failed">Error: {_e(run.error)}</p>')
    if log is not None:
        overrides = log.attrs.get("overrides") or []
        if isinstance(overrides, str):
            overrides = [overrides]
        if overrides:
            parts.append(f"<p>Overrides: <code>{_e(' '.join(map(str, overrides)))}</code></p>")
        parts.append(f"<p>msev {_e(log.attrs.get('msev_version', '?'))}</p>")
        config = yaml.safe_dump(log.config, sort_keys=False, allow_unicode=True)
        parts.append(f"<pre>{_e(config)}</pre>")
    parts.append("</details>")
    return "\n".join(parts)


def write_index(out_dir, root, runs, figures, skipped, tables) -> Path:
    """Write ``out_dir/index.html``.

    Parameters
    ----------
    out_dir : Path
    root : Path
        The report's PATH, shown in the heading.
    runs : list of msev_cli.report.tables.Run
    figures : list of FigureEntry
    skipped : list of str
        One line per paper figure that no log could provide.
    tables : list of TableEntry

    Returns
    -------
    Path
    """
    out_dir = Path(out_dir)
    paper = [f for f in figures if f.kind == "paper"]
    comparison = [f for f in figures if f.kind == "comparison"]
    sweep = [f for f in figures if f.kind not in ("paper", "comparison")]
    problems = [r for r in runs if r.status != "complete"]
    body = [f"<h1>msev report: <code>{_e(root)}</code></h1>"]
    body.append(
        f"<p>{len(runs)} log(s), {len(problems)} failed or unreadable; "
        f"{len(figures)} figure(s), {len(tables)} table(s). msev {_e(__version__)}.</p>"
    )
    body.append('<p id="image-check">Checking images…</p>')
    toc = ['<a href="#figures">Figures</a>']
    if comparison:
        toc.insert(0, '<a href="#comparison">Controllers compared</a>')
    if sweep:
        toc.append('<a href="#sweep">Sweep figures</a>')
    toc += ['<a href="#tables">Tables</a>', '<a href="#runs">Runs</a>']
    body.append(f"<p>{' · '.join(toc)}</p>")
    if problems:
        body.append('<h2 id="problems">Failed or unreadable runs</h2><ul>')
        body += [
            f'<li class="failed"><code>{_e(r.label)}</code> [{_e(r.status)}]: '
            f"{_e(r.error or 'no error recorded')}</li>"
            for r in problems
        ]
        body.append("</ul>")
    if comparison:
        body.append('<h2 id="comparison">Controllers compared</h2>')
        body += [_figure(f) for f in comparison]
    body.append('<h2 id="figures">Figures of the paper</h2>')
    body += [_figure(f) for f in paper]
    if skipped:
        body.append("<h3>Not drawn</h3><ul>")
        body += [f"<li>{_e(line)}</li>" for line in skipped]
        body.append("</ul>")
    if sweep:
        body.append('<h2 id="sweep">Sweep figures</h2>')
        body += [_figure(f) for f in sweep]
    body.append('<h2 id="tables">Tables</h2>')
    body += [_table(t) for t in tables]
    body.append('<h2 id="runs">Runs and their configs</h2>')
    body += [_run(r) for r in runs]
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>msev report: {_e(root)}</title><style>{_CSS}</style></head>\n<body>\n"
        + "\n".join(body)
        + f"\n<script>{_SCRIPT}</script>\n</body></html>\n"
    )
    path = out_dir / INDEX_NAME
    path.write_text(page, encoding="utf-8")
    return path
