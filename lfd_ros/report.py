"""The main job's report: ``index.html`` with figures and tables, and ``metrics.json``.

A report is built section by section (text, tables, images written by matplotlib into the report
folder, videos rendered offscreen (``.mp4``/``.webm`` embedded as HTML5 video, GIF/WebP as
images), key figures); :meth:`Report.write` writes both files at once, so the HTML and the JSON
always hold the same numbers. No rclpy.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Section:
    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[tuple[list[str], list[list[Any]]]] = field(default_factory=list)
    images: list[tuple[str, str]] = field(default_factory=list)  # (relative path, caption)


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return 'n/a' if math.isnan(value) else f'{value:.4g}'
    return html.escape(str(value))


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


VIDEO_TYPES = {'.mp4': 'video/mp4', '.webm': 'video/webm'}


def _figure(rel: str, caption: str) -> str:
    """One figure of a section: a video (``.mp4``, ``.webm``: an HTML5 ``<video>``, looping,
    with a link to the file for browsers that cannot play it) or an image (PNG, SVG, and
    animated GIF/WebP, which an ``<img>`` plays)."""
    src, alt = html.escape(rel), html.escape(caption)
    kind = VIDEO_TYPES.get(Path(rel).suffix.lower())
    if kind is None:
        media = f'<img src="{src}" alt="{alt}">'
    else:
        media = (f'<video controls loop muted playsinline preload="metadata" title="{alt}">'
                 f'<source src="{src}" type="{kind}"><a href="{src}">{alt}</a></video>')
    return f'<figure>{media}<figcaption>{alt}</figcaption></figure>'


class Report:
    """Collects sections and metrics; writes ``index.html`` and ``metrics.json``."""

    def __init__(self, folder: str | Path, title: str) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.title = title
        self.sections: list[Section] = []
        self.metrics: dict[str, Any] = {}

    def section(self, title: str) -> Section:
        sec = Section(title)
        self.sections.append(sec)
        return sec

    def image_path(self, name: str) -> Path:
        """Where a figure named ``name`` goes (inside the report folder)."""
        path = self.folder / 'img' / name
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def write(self) -> Path:
        body = [f'<h1>{html.escape(self.title)}</h1>']
        for sec in self.sections:
            body.append(f'<h2>{html.escape(sec.title)}</h2>')
            body += [f'<p>{html.escape(p)}</p>' for p in sec.paragraphs]
            for header, rows in sec.tables:
                head = ''.join(f'<th>{html.escape(h)}</th>' for h in header)
                lines = ''.join('<tr>' + ''.join(f'<td>{_cell(c)}</td>' for c in row) + '</tr>'
                                for row in rows)
                body.append(f'<table><tr>{head}</tr>{lines}</table>')
            body += [_figure(rel, caption) for rel, caption in sec.images]
        style = ('body{font-family:sans-serif;max-width:1100px;margin:2em auto}'
                 'table{border-collapse:collapse;margin:1em 0}'
                 'td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}'
                 'img,video{max-width:100%}')
        page = (f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>'
                f'{html.escape(self.title)}</title><style>{style}</style></head><body>'
                + '\n'.join(body) + '</body></html>\n')
        index = self.folder / 'index.html'
        tmp = index.with_suffix('.tmp')
        tmp.write_text(page)
        tmp.replace(index)
        metrics = self.folder / 'metrics.json'
        tmp = metrics.with_suffix('.tmp')
        tmp.write_text(json.dumps(_jsonable(self.metrics), indent=2, sort_keys=True) + '\n')
        tmp.replace(metrics)
        return index
