"""The main job's report: figures and tables from its results and its bags (no rclpy).

Sections: the demonstrations (outcomes, skill maps), the feature ranking (table, histograms of the
plain and weighted scores), the segmentation against the ground truth (per-demonstration plots of
the selected features with true phase boundaries, offline and live detections; F1 and covering),
the learned skills (the task's hand path, DMP reproduction against the demonstrations), the
generalization results (success table, stick trajectories) and the time each stage took.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from lfd_ros.core.demo import Demonstration  # noqa: E402
from lfd_ros.core.features import normalize  # noqa: E402
from lfd_ros.report import Report  # noqa: E402
from lfd_ros.viz.feature_plots import plot_skill_map  # noqa: E402


def _mean(values: Sequence[float]) -> float:
    vals = [v for v in values if v == v]
    return float(np.mean(vals)) if vals else float('nan')


def _save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=90, bbox_inches='tight')
    plt.close(fig)


def demonstrations_section(report: Report, results: dict[str, Any],
                           demos: Sequence[Demonstration], ranked: list[str]) -> None:
    sec = report.section('Demonstrations')
    outs = results.get('demonstrations', [])
    sec.paragraphs.append(
        f'{sum(bool(o.get("success")) for o in outs)} of {len(outs)} scripted teleoperated '
        f'demonstrations succeeded ({results.get("task", "")}: the task\'s own success '
        'criterion), judged by the scripted teleoperator for this report only: learned from '
        'every recorded demonstration.')
    for left in results.get('learning_left_out', []):
        sec.paragraphs.append(f'left out of learning: {Path(left["bag"]).name} '
                              f'({left["reason"]})')
    sec.tables.append((['demonstration', 'success', 'message'],
                       [[o.get('demo_id', ''), bool(o.get('success')), o.get('message', '')]
                        for o in outs]))
    if demos:
        normed, _const = normalize(list(demos))
        for demo in normed[:3]:
            path = report.image_path(f'skill_map_{demo.name}.png')
            plot_skill_map(demo, path, features=ranked or None, max_features=40)
            sec.images.append((f'img/{path.name}',
                               f'skill map of {demo.name}: the 40 best-ranked features, '
                               'normalized across the demonstrations; dashed: true phases'))


def features_section(report: Report, results: dict[str, Any]) -> None:
    feats = results.get('features', {})
    ranking = feats.get('ranking', [])
    sec = report.section('Feature ranking')
    sec.paragraphs.append(f'Selected ({feats.get("method", "")}): '
                          f'{", ".join(feats.get("selected", []))}.')
    for warning in feats.get('warnings', []):
        sec.paragraphs.append(f'warning: {warning}')
    sec.tables.append((['rank', 'feature', 'correlation', 'DTW distance', 'weighted score',
                        'p-value', 'selected'],
                       [[i + 1, r['name'], r['correlation'], r['dtw_distance'],
                         r['weighted_score'], r['p_value'], r['selected']]
                        for i, r in enumerate(ranking[:25])]))
    live = [r for r in ranking if not r['constant']]
    if live:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
        axes[0].hist([r['correlation'] for r in live], bins=30, color='tab:blue')
        axes[0].set_title('plain score (mean aligned correlation)')
        axes[1].hist([r['weighted_score'] for r in live], bins=30, color='tab:orange')
        axes[1].set_title('weighted score (DTW-weighted)')
        for ax in axes:
            ax.set_ylabel('features')
        path = report.image_path('score_histograms.png')
        _save(fig, path)
        sec.images.append(('img/score_histograms.png',
                           f'scores of the {len(live)} non-constant features'))


def segmentation_section(report: Report, results: dict[str, Any],
                         demos: Sequence[Demonstration]) -> None:
    seg = results.get('segmentation', {})
    offline = seg.get('offline', [])
    live = seg.get('live', {})
    raw = seg.get('live_detector', {})
    sec = report.section('Segmentation against the ground truth')
    sec.paragraphs.append(
        f'Offline (MAP, segment_bag): mean F1 {_mean([b["f1"] for b in offline]):.3f}, mean '
        f'covering {_mean([b["covering"] for b in offline]):.3f}. Live (on the sensor topics '
        f'while demonstrating, after the live sensory filter): mean F1 '
        f'{live.get("mean_f1", float("nan")):.3f}, mean covering '
        f'{live.get("mean_covering", float("nan")):.3f}, median delay '
        f'{live.get("median_delay_s", float("nan")):.2f} s; the raw online detections: mean F1 '
        f'{raw.get("mean_f1", float("nan")):.3f}, mean covering '
        f'{raw.get("mean_covering", float("nan")):.3f}, median delay '
        f'{raw.get("median_delay_s", float("nan")):.2f} s. F1 margin 0.25 s.')
    live_by = {d['demo_id']: d for d in live.get('demos', [])}
    rows = []
    for b in offline:
        demo_id = next((d.name for d in demos if Path(d.source).name == b['bag']), b['bag'])
        lv = live_by.get(demo_id, {})
        rows.append([b['bag'], b['f1'], b['covering'], len(b['changepoints']),
                     lv.get('f1', float('nan')), lv.get('covering', float('nan')),
                     len(lv.get('detected', []))])
    sec.tables.append((['bag', 'offline F1', 'offline covering', 'offline changepoints',
                        'live F1', 'live covering', 'live changepoints'], rows))
    selected = results.get('features', {}).get('selected', [])[:4]
    for demo, b in list(zip(demos, offline, strict=False))[:3]:
        names = [n for n in selected if demo.has(n)]
        if not names:
            continue
        fig, ax = plt.subplots(figsize=(10, 2.8))
        for name in names:
            col = demo.column(name)
            span = float(np.ptp(col)) or 1.0
            ax.plot(demo.t, (col - col.min()) / span, lw=1, label=name)
        for k, i in enumerate(demo.phase_boundaries()):
            ax.axvline(float(demo.t[i]), color='k', ls='--', lw=0.8,
                       label='true phase change' if k == 0 else None)
        for k, i in enumerate(b['changepoints']):
            if 0 < i < demo.n_samples:
                ax.axvline(float(demo.t[i]), color='tab:red', lw=1.2,
                           label='offline changepoint' if k == 0 else None)
        lv = live_by.get(demo.name)
        if lv:
            for k, i in enumerate(lv['detected']):
                if 0 < i < demo.n_samples:
                    ax.axvline(float(demo.t[i]), color='tab:green', lw=1, ls=':',
                               label='live changepoint' if k == 0 else None)
        ax.set_xlabel('time (s)')
        ax.set_title(f'{demo.name}: selected features, true phases and detections')
        ax.legend(fontsize=6, loc='upper right', ncol=2)
        path = report.image_path(f'segmentation_{demo.name}.png')
        _save(fig, path)
        sec.images.append((f'img/{path.name}', f'segmentation of {demo.name}'))


def skills_section(report: Report, results: dict[str, Any], demos: Sequence[Demonstration],
                   reproductions: dict[str, np.ndarray], hand: str) -> None:
    learning = results.get('learning', {})
    sec = report.section('Learned skills')
    seg = results.get('config', {}).get('segmentation', 'bocpd')
    sec.paragraphs.append(
        'Skills cut at the ' + ('ground-truth phases of the demonstrations -- EVALUATION '
                                'OPTION (--segmentation phases): privileged information that '
                                "a person's recording does not have; the BOCPD segmentation "
                                'above is scored, not used for learning'
                                if seg == 'phases' else 'BOCPD changepoints (the segmenter; '
                                'the ground-truth phases are read only to score it)')
        + '; one Cartesian DMP per skill, learned from every successful demonstration.')
    sec.tables.append((['skill', 'space', 'task frame', 'duration (s)', 'gripper start',
                        'gripper end', 'demonstrations'],
                       [[s['name'], s['space'], s['frame'], s['duration'], s['gripper_start'],
                         s['gripper_end'], s['n_demonstrations']]
                        for s in learning.get('skills', [])]))
    errors = results.get('reproduction', {})
    if errors:
        sec.paragraphs.append(
            'Reproduction of each demonstration by the learned task, planned for that '
            "demonstration's stick and goal poses (hand path, symmetric mean closest-point "
            'distance): '
            f'median error {errors.get("median_error_m", float("nan")) * 1000:.1f} mm, '
            f'{errors.get("median_error_pct", float("nan")):.2f} % of the motion range.')
    cols = [f'{hand}_hand/position_{a}' for a in 'xyz']
    shown = [d for d in demos if all(d.has(c) for c in cols)][:3]
    if shown:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
        for demo in shown:
            for ax, col in zip(axes, cols, strict=False):
                line, = ax.plot(demo.t, demo.column(col), lw=1, label=f'{demo.name} (demo)')
                rep = reproductions.get(demo.name)
                if rep is not None and len(rep):
                    ax.plot(rep[:, 0], rep[:, 1 + cols.index(col)], lw=1.2, ls='--',
                            color=line.get_color(), label=f'{demo.name} (DMP)')
        for ax, col in zip(axes, cols, strict=False):
            ax.set_title(col)
            ax.set_xlabel('time (s)')
        axes[0].legend(fontsize=6)
        path = report.image_path('dmp_vs_demonstrations.png')
        _save(fig, path)
        sec.images.append(('img/dmp_vs_demonstrations.png',
                           'hand position: demonstrations (solid) and the learned task planned '
                           'for the same poses (dashed)'))


def generalization_section(report: Report, results: dict[str, Any]) -> None:
    ex = results.get('execution', {})
    runs = ex.get('runs', [])
    sec = report.section('Generalization to new object and goal poses')
    sec.paragraphs.append(
        f'Success inside the demonstrated range: {ex.get("success_inside", float("nan")):.0%} '
        f'({sum(r["success"] for r in runs if r["kind"] == "inside")} of '
        f'{sum(r["kind"] == "inside" for r in runs)}); outside it by up to 10 cm: '
        f'{ex.get("success_outside", float("nan")):.0%} '
        f'({sum(r["success"] for r in runs if r["kind"] == "outside")} of '
        f'{sum(r["kind"] == "outside" for r in runs)}).')
    sec.tables.append((['#', 'range', 'object x', 'object y', 'goal x', 'goal y', 'success',
                        'max lift (m)', 'place error (m)', 'message'],
                       [[i, r['kind'], r['object_pose'][0], r['object_pose'][1],
                         r['goal_pose'][0], r['goal_pose'][1], r['success'],
                         r.get('max_lift', float('nan')), r.get('place_error', float('nan')),
                         r.get('message', '')] for i, r in enumerate(runs)]))
    paths = [r for r in runs if r.get('object_path')]
    if paths:
        fig, ax = plt.subplots(figsize=(5.5, 5))
        for _i, r in enumerate(paths[:8]):
            p = np.asarray(r['object_path'])
            line, = ax.plot(p[:, 0], p[:, 1], lw=1, label=f'#{runs.index(r)}'
                            f' {"ok" if r["success"] else "fail"}')
            ax.plot(*r['goal_pose'][:2], marker='x', color=line.get_color())
            ax.plot(*r['object_pose'][:2], marker='o', color=line.get_color(), ms=4)
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_aspect('equal')
        ax.legend(fontsize=6)
        ax.set_title('object paths (o: start, x: goal)')
        path = report.image_path('executions.png')
        _save(fig, path)
        sec.images.append(('img/executions.png', 'object trajectories of the executions'))


def times_section(report: Report, results: dict[str, Any]) -> None:
    times = results.get('stage_seconds', {})
    sec = report.section('Time per stage')
    sec.tables.append((['stage', 'seconds'], [[k, v] for k, v in times.items()]
                       + [['total', sum(times.values())]]))


def build_job_report(folder: str | Path, results: dict[str, Any], demos: Sequence[Demonstration],
                     *, reproductions: dict[str, np.ndarray] | None = None,
                     hand: str = 'right') -> Report:
    """The report of a main-job run, figures drawn; add :func:`times_section`, then ``write()``."""
    task = str(results.get('task', 'stick_grasp'))
    report = Report(folder, f'lfd_ros: learning the {task} task from teleoperation')
    if results.get('task_description'):
        report.section('Task').paragraphs.append(
            f'{task}: {results["task_description"]} Its features, as the scorer ranked them '
            'from the demonstrations: '
            f'{", ".join(results.get("features", {}).get("selected", []))}'
            ' (selected; the full ranking below).')
    ranked = [r['name'] for r in results.get('features', {}).get('ranking', [])]
    demonstrations_section(report, results, demos, ranked)
    features_section(report, results)
    segmentation_section(report, results, demos)
    skills_section(report, results, demos, reproductions or {}, hand)
    generalization_section(report, results)
    report.metrics = results
    return report
