"""lfd_ros.io.task_parameters.perceive_bag: a recorded bag's perceived task parameters."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'core' / 'skills'))
from synthetic_task import grid_demos, write_bag  # noqa: E402

from lfd_ros.core.skills.task_parameters import TaskParameterError  # noqa: E402
from lfd_ros.io.task_parameters import perceive_bag  # noqa: E402


def test_perceive_bag_gives_the_poses_and_warns_on_far_annotations(tmp_path: Path) -> None:
    d = grid_demos(2)[1]
    off = {'object_pose': (np.array(d.parameters['object_pose']) + [0, 0.015, 0, 0, 0, 0, 0]
                           ).tolist(), 'goal_pose': d.parameters['goal_pose']}
    bag = write_bag(tmp_path / 'demo_1', d, parameters=off)
    params, warnings = perceive_bag(bag)
    np.testing.assert_allclose(params['object_pose'], d.parameters['object_pose'], atol=1e-6)
    np.testing.assert_allclose(params['goal_pose'], d.parameters['goal_pose'], atol=1e-6)
    assert len(warnings) == 1 and 'object_pose is 1.5 cm' in warnings[0]
    assert str(bag) in warnings[0]
    bare = write_bag(tmp_path / 'bare', d.select(d.feature_names[:8]), parameters={})
    with pytest.raises(TaskParameterError, match=f'{bare}.*no object pose'):
        perceive_bag(bare)
    with pytest.raises(TaskParameterError, match='no object pose'):
        perceive_bag(bag, ['/lfd/cup/pose'])


def test_annotate_bag_stores_the_perceived_parameters_beside_the_annotations(
        tmp_path: Path) -> None:
    from lfd_ros.io.bags import custom_data, read_bag
    from lfd_ros.io.task_parameters import annotate_bag, main
    d = grid_demos(2)[1]
    off = {'object_pose': (np.array(d.parameters['object_pose']) + [0, 0.015, 0, 0, 0, 0, 0]
                           ).tolist(), 'goal_pose': d.parameters['goal_pose']}
    bag = write_bag(tmp_path / 'demo_1', d, parameters=off)
    n_before = sum(1 for _ in read_bag(bag))
    warnings = annotate_bag(bag)
    meta = custom_data(bag)
    assert meta['parameters'] == off                      # the annotation is kept as it was
    np.testing.assert_allclose(meta['perceived_parameters']['object_pose'],
                               d.parameters['object_pose'], atol=1e-6)
    assert meta['parameter_warnings'] == warnings and 'object_pose is 1.5 cm' in warnings[0]
    assert sum(1 for _ in read_bag(bag)) == n_before     # the bag still reads, whole
    bare = write_bag(tmp_path / 'bare', d.select(d.feature_names[:8]), parameters={})
    assert main([str(bare)]) == 0                        # nothing perceived: said, stored
    assert 'no object pose' in custom_data(bare)['perception_error']
    assert main([str(tmp_path / 'missing')]) == 1
