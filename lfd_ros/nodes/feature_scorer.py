"""``feature_scorer``: scores the features of a task's demonstration bags, publishes the selection.

Service ``/lfd/score_features`` (lfd_msgs/ScoreFeatures): bag paths or a task folder, each
relative to (or inside) one of the ``bag_roots`` parameter's folders — a path that leaves them
(``..``, absolute elsewhere, a symlink out) is refused. With ``candidates`` (e.g. the features
the robot in use streams, when the bags were recorded on another robot) the selection is made
among them only (:func:`lfd_ros.core.selection.restrict_scoring`; a warning names the selected
features that are not candidates). The reply ranks every feature
(lfd_msgs/FeatureScore, best first) and holds the selection; the selection is also published on
``/lfd/feature_selection`` with transient-local durability, so a segmenter started later gets it.

Parameters: :class:`lfd_ros.nodes.specs.feature_scorer.FeatureScorerParams` (their table is
in the README, generated from it).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from rclpy.node import Node

from lfd_msgs.msg import FeatureScore, FeatureSelection
from lfd_msgs.srv import ScoreFeatures

from lfd_ros import topics
from lfd_ros.client import latched_qos
from lfd_ros.core import validation as val
from lfd_ros.core.selection import SELECTIONS, TaskScoring, restrict_scoring, score_and_select
from lfd_ros.errors import LfdError
from lfd_ros.io.demos import load_task
from lfd_ros.io.errors import PathError
from lfd_ros.io.paths import resolve_in_roots
from lfd_ros.nodes import conversions as conv
from lfd_ros.nodes import params, runtime
from lfd_ros.nodes.specs.feature_scorer import FeatureScorerParams


def selection_msg(result: TaskScoring, task: str, stamp: Any) -> FeatureSelection:
    return conv.feature_selection(result, task, stamp, FeatureSelection, FeatureScore)


def score_msgs(result: TaskScoring) -> list[FeatureScore]:
    return conv.feature_scores(result, FeatureScore)


class FeatureScorerNode(Node):
    """Scores demonstrations on request; keeps the latest selection published."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('feature_scorer', **kwargs)
        self.params = p = params.declare(self, FeatureScorerParams)
        self.roots = [Path(r).resolve() for r in p.bag_roots if r]
        self.method = p.method
        self.threshold = p.threshold
        self.band = p.band
        self.rate = p.rate
        self.n_jobs = max(1, p.n_jobs)
        self.n_surrogates = p.n_surrogates
        self.seed = p.seed
        qos = latched_qos()
        self.selection_pub = self.create_publisher(FeatureSelection, topics.FEATURE_SELECTION,
                                                   qos)
        self.create_service(ScoreFeatures, topics.SCORE_FEATURES, self.score_callback)
        folder = p.task_folder
        if folder:
            try:
                among = val.check_features([c for c in p.candidates if c], 'candidates')
                self.score([], folder, self.method, self.threshold, among or None)
            except (LfdError, ValueError) as err:
                self.get_logger().error(f'scoring {folder!r} at start-up failed: {err}')
        self.get_logger().info(f'feature_scorer ready; bag roots {[str(r) for r in self.roots]}')

    def score(self, bag_paths: list[str], task_folder: str, method: str,
              threshold: float, candidates: list[str] | None = None) -> tuple[TaskScoring, str]:
        if bag_paths and task_folder:
            raise PathError('give bag_paths or task_folder, not both')
        if not bag_paths and not task_folder:
            raise PathError('give bag_paths or a task_folder')
        if bag_paths:
            source: Any = [resolve_in_roots(p, self.roots) for p in bag_paths]
        else:
            source = resolve_in_roots(task_folder, self.roots)
        demos = load_task(source, rate=self.rate)
        result = score_and_select(demos, method=method or self.method,
                                  threshold=threshold or self.threshold or None,
                                  band=self.band, n_jobs=self.n_jobs,
                                  n_surrogates=self.n_surrogates, seed=self.seed)
        if candidates:
            result = restrict_scoring(result, candidates)
        task = demos[0].task
        self.selection_pub.publish(selection_msg(result, task,
                                                 self.get_clock().now().to_msg()))
        return result, task

    def score_callback(self, request: ScoreFeatures.Request,
                       response: ScoreFeatures.Response) -> ScoreFeatures.Response:
        method = request.method or self.method
        try:
            # the limits of ScoreFeatures.srv, checked before any bag is read: the paths
            # de-duplicated (5000 copies of one path are one path) and bounded
            bag_paths = val.check_paths(list(request.bag_paths))
            val.check_path(request.task_folder, 'task_folder')
            val.check_choice(method, 'method', SELECTIONS)
            val.check_number(request.threshold, 'threshold', lo=0.0, hi=1.0)
            candidates = val.check_features(list(request.candidates), 'candidates')
            result, task = self.score(bag_paths, request.task_folder, method,
                                      float(request.threshold), candidates)
        except (LfdError, ValueError) as err:
            response.success = False
            response.message = val.error_message(err)
            self.get_logger().warning(f'score request refused: {response.message}')
            return response
        except Exception as err:  # never crash the node on one request
            response.success = False
            response = ScoreFeatures.Response(success=False, message=val.error_message(err))
            self.get_logger().error(response.message)
            return response
        response.success = True
        sel = result.selection
        response.message = (f'{task}: {len(result.scores.feature_names)} features scored over '
                            f'{len(result.scores.demo_names)} demonstrations; {len(sel.features)}'
                            f' selected ({sel.method})')
        response.scores = score_msgs(result)
        response.selection = selection_msg(result, task, self.get_clock().now().to_msg())
        warnings = list(result.warnings)
        if result.other is not None:
            warnings.append(f'{result.other.method} selection: '
                            + ', '.join(result.other.features))
        response.warnings = warnings
        return response


COMPONENT = runtime.Component(FeatureScorerNode, 'feature_scorer')
main = COMPONENT.main


if __name__ == '__main__':
    main(sys.argv)
