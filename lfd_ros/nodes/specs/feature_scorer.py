"""The parameters of ``feature_scorer``."""

from __future__ import annotations

from dataclasses import dataclass

from lfd_ros.nodes.params import POSITIVE, NodeParams, Range, param

#: ``lfd_ros.core.selection.SELECTIONS`` (a test keeps them equal)
SELECTIONS = ('threshold', 'permutation')


def _some_root(roots: tuple[str, ...]) -> bool:
    return any(roots)


@dataclass(frozen=True)
class FeatureScorerParams(NodeParams):
    """Scores the features of a task's bags (DTW + correlation), publishes the selection."""

    bag_roots: tuple[str, ...] = param(['bags'], 'the folders requests may read bags from',
                                       check=_some_root, expect='at least one folder')
    method: str = param('threshold', 'the selection: a score threshold or a permutation test',
                        choices=SELECTIONS)
    threshold: float = param(0.0, 'the threshold (0: T = 0.9 for threshold, q = 0.05 for '
                                  'permutation)', range=Range(0.0, 1.0))
    band: float = param(0.1, 'the DTW band (a fraction of the length)',
                        range=Range(0.0, 1.0, low_open=True))
    rate: float = param(100.0, 'feature rate the demonstrations are resampled to', unit='Hz',
                        range=POSITIVE)
    n_jobs: int = param(2, 'threads (less than 1: 1)')
    n_surrogates: int = param(20, 'surrogates of the permutation test', range=Range(1))
    seed: int = param(0, 'seed of the permutation test')
    task_folder: str = param('', "score this folder at start-up ('': none)")
    candidates: tuple[str, ...] = param([''], 'the start-up scoring selects only among these '
                                              "features (['']: among all), e.g. those the "
                                              'robot in use streams')
