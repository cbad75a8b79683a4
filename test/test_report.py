"""The report writer: index.html and metrics.json hold the same figures; images are referenced."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from lfd_ros.report import Report  # noqa: E402


def test_report_files(tmp_path: Path) -> None:
    report = Report(tmp_path / 'report', 'Stick grasp')
    sec = report.section('Segmentation')
    sec.paragraphs.append('F1 <against> the ground truth')
    sec.tables.append((['demo', 'F1', 'ok'], [['d0', 0.91234, True], ['d1', float('nan'), False]]))
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    img = report.image_path('f1.png')
    fig.savefig(img)
    plt.close(fig)
    sec.images.append((str(img.relative_to(report.folder)), 'F1 per demo'))
    report.metrics['segmentation'] = {'f1': [0.91234, float('nan')]}
    index = report.write()

    page = index.read_text()
    assert '<h2>Segmentation</h2>' in page
    assert 'F1 &lt;against&gt; the ground truth' in page
    assert '<td>0.9123</td>' in page and '<td>n/a</td>' in page and '<td>yes</td>' in page
    assert 'src="img/f1.png"' in page
    assert (report.folder / 'img' / 'f1.png').stat().st_size > 0
    metrics = json.loads((report.folder / 'metrics.json').read_text())
    assert metrics == {'segmentation': {'f1': [0.91234, None]}}
