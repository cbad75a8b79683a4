"""The report embeds rendered videos: MP4/WebM as HTML5 video, animated GIF/WebP as images."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path

from lfd_ros.report import Report


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))


def test_videos_are_embedded(tmp_path: Path) -> None:
    report = Report(tmp_path / 'report', 'Stick grasp')
    sec = report.section('Videos')
    sec.images += [('video/demo "1".mp4', 'demonstration 1'),
                   ('video/exec_outside.WEBM', 'execution outside the range'),
                   ('video/exec_inside.gif', 'execution inside the range'),
                   ('img/f1.png', 'F1 per demo')]
    parser = _Tags()
    parser.feed(report.write().read_text())
    sources = [(a['src'], a['type']) for t, a in parser.tags if t == 'source']
    assert sources == [('video/demo "1".mp4', 'video/mp4'),
                       ('video/exec_outside.WEBM', 'video/webm')]
    assert sum(t == 'video' for t, _ in parser.tags) == 2
    images = [a['src'] for t, a in parser.tags if t == 'img']
    assert images == ['video/exec_inside.gif', 'img/f1.png']
    links = [a['href'] for t, a in parser.tags if t == 'a']   # fallback links to the videos
    assert links == ['video/demo "1".mp4', 'video/exec_outside.WEBM']
