"""The paper's observation on the simulated stick-grasp demonstrations (skips without them).

On the stick-grasp task, the gripper opening and the grasping (right) hand's force rank among
the top features, and joints that do not move rank low (sec. III-B / IV of the paper).
Demonstrations: ``bags/stick_grasp/`` (written by ``lfd demos``) or ``$LFD_STICK_GRASP_BAGS``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from lfd_ros.core.scoring import FeatureScorer
from lfd_ros.io.bags import find_bags

ROOT = Path(__file__).resolve().parents[2]
FOLDER = Path(os.environ.get('LFD_STICK_GRASP_BAGS', ROOT / 'bags' / 'stick_grasp'))


def _bags() -> list[Path]:
    try:
        return find_bags(FOLDER) if FOLDER.is_dir() else []
    except Exception:
        return []


pytestmark = pytest.mark.skipif(len(_bags()) < 3,
                                reason=f'fewer than 3 stick-grasp bags in {FOLDER}')


def test_gripper_and_grasping_force_rank_top_still_joints_low() -> None:
    from lfd_ros.io.demos import load_task
    demos = load_task(_bags(), rate=50.0)
    scores = FeatureScorer(band=0.1, n_jobs=2).fit(demos).scores_
    ranked = scores.ranked_names()
    n = len(ranked)
    top = max(10, n // 10)
    assert scores.rank_of('right_hand/gripper_opening') < top, ranked[:top]
    # the grasping hand's force: the fingers' grip force (GripperState) ...
    assert scores.rank_of('right_hand/grip_force') < top, ranked[:top]
    # ... and the wrist force/torque sensor's force (noisier: contact chatter), in the top third
    forces = [f'wrench/right_hand/force_{c}' for c in 'xyz']
    assert min(scores.rank_of(f) for f in forces) < n // 3, ranked[:n // 3]
    # joints that do not move (range below 1 mrad over every demonstration) rank in the
    # bottom half
    still = []
    for name in scores.feature_names:
        if name.startswith('joint/') and name.endswith('/position'):
            col = np.concatenate([d.column(name) for d in demos])
            if np.ptp(col) < 1e-3:
                still.append(name)
    for name in still:
        assert scores.rank_of(name) >= n // 2, (name, scores.rank_of(name))
