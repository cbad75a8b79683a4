"""A learned task: its ordered skills (DMPs) plus the features that mattered."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lfd_ros.core.dmp import DMP, CartesianDMP

FloatArray = NDArray[np.float64]
POSE_DIMENSIONS = ('x', 'y', 'z', 'qw', 'qx', 'qy', 'qz')


@dataclass
class Skill:
    """One segment of a task learned as a DMP from every demonstration.

    ``weights`` (n_basis, k) are fitted over all demonstrations; ``demo_weights``
    (n_demos, n_basis, k) one demonstration each, with ``demo_parameters`` (n_demos, p) their
    task-parameter vectors, for the locally weighted regression of the weights.
    ``start`` / ``goal`` (mean demonstrated) and ``goal_relative`` are poses in the skill's task
    ``frame`` (Cartesian skills are learned in it) or joint vectors (joint skills).
    """

    name: str
    task: str
    index: int
    space: str                     # 'cartesian' or 'joint'
    dimensions: tuple[str, ...]
    frame: str
    n_basis: int
    duration: float
    gripper_start: float
    gripper_end: float
    weights: FloatArray
    start: FloatArray
    goal: FloatArray
    goal_relative: FloatArray
    demo_weights: FloatArray
    demo_parameters: FloatArray
    hand: str = 'right'
    gripper_switch: float = -1.0   # fraction of the skill where the gripper switches; <0: none
    alpha_z: float = 25.0
    alpha_x: float = 4.6
    widths: str = 'paper'
    # the frames whose x, y, yaw make up ``demo_parameters`` (the perceived task parameters'
    # frames; the default is what libraries stored before it was recorded held)
    parameter_frames: tuple[str, ...] = ('object', 'goal')
    signals: tuple[str, ...] = ()  # the recorded features the skill reproduces
    segmentation: str = ''         # how the skill was cut ('bocpd', 'ground_truth', 'given')
    # the DMPs' start term (Eq. (2) of Pastor et al. 2009, lfd_ros.core.dmp.discrete); False in
    # libraries stored before it existed
    start_term: bool = False

    @property
    def n_demonstrations(self) -> int:
        return int(self.demo_weights.shape[0])

    def dmp(self, weights: FloatArray | None = None) -> DMP | CartesianDMP:
        """The skill's DMP with its learned (or the given) weights."""
        w = self.weights if weights is None else weights
        if self.space == 'cartesian':
            c = CartesianDMP(self.n_basis, alpha_z=self.alpha_z, alpha_x=self.alpha_x,
                             widths=self.widths, start_term=self.start_term)
            return c.set_weights(w, y0=self.start, g=self.goal, tau=self.duration,
                                 n_demonstrations=self.n_demonstrations)
        d = DMP(self.n_basis, alpha_z=self.alpha_z, alpha_x=self.alpha_x, widths=self.widths,
                start_term=self.start_term)
        return d.set_weights(w, y0=self.start, g=self.goal, tau=self.duration,
                             n_demonstrations=self.n_demonstrations)

    def arrays(self) -> dict[str, FloatArray]:
        return {'weights': self.weights, 'start': self.start, 'goal': self.goal,
                'goal_relative': self.goal_relative, 'demo_weights': self.demo_weights,
                'demo_parameters': self.demo_parameters}

    def meta(self) -> dict[str, Any]:
        return {'name': self.name, 'task': self.task, 'index': self.index, 'space': self.space,
                'dimensions': list(self.dimensions), 'frame': self.frame,
                'n_basis': self.n_basis, 'duration': self.duration,
                'gripper_start': self.gripper_start, 'gripper_end': self.gripper_end,
                'hand': self.hand, 'gripper_switch': self.gripper_switch,
                'alpha_z': self.alpha_z, 'alpha_x': self.alpha_x,
                'widths': self.widths, 'parameter_frames': list(self.parameter_frames),
                'signals': list(self.signals), 'segmentation': self.segmentation,
                'start_term': self.start_term}

    @classmethod
    def from_parts(cls, meta: dict[str, Any], arrays: dict[str, FloatArray]) -> Skill:
        return cls(name=meta['name'], task=meta['task'], index=int(meta['index']),
                   space=meta['space'], dimensions=tuple(meta['dimensions']),
                   frame=meta['frame'], n_basis=int(meta['n_basis']),
                   duration=float(meta['duration']),
                   gripper_start=float(meta['gripper_start']),
                   gripper_end=float(meta['gripper_end']), hand=meta.get('hand', 'right'),
                   gripper_switch=float(meta.get('gripper_switch', -1.0)),
                   alpha_z=float(meta.get('alpha_z', 25.0)),
                   alpha_x=float(meta.get('alpha_x', 4.6)),
                   widths=meta.get('widths', 'paper'),
                   parameter_frames=tuple(meta.get('parameter_frames', ('object', 'goal'))),
                   signals=tuple(meta.get('signals', ())),
                   segmentation=str(meta.get('segmentation', '')),
                   start_term=bool(meta.get('start_term', False)), **arrays)


@dataclass
class Task:
    """Ordered skills of a task plus the features that mattered (the feature selection, or the
    hand position without one) and recognition templates over those features."""

    name: str
    robot: str
    skills: list[Skill]
    features: tuple[str, ...]
    n_demonstrations: int
    learned_at: float = 0.0
    templates: list[FloatArray] = field(default_factory=list)  # feature windows for recognition
    # not stored: what learning noticed (annotations far from the perceived parameters, ...)
    warnings: list[str] = field(default_factory=list)
    # not stored: the perceived task parameters of each demonstration
    parameters: list[dict[str, list[float]]] = field(default_factory=list)

    @property
    def hand(self) -> str:
        return self.skills[0].hand if self.skills else 'right'

    def recognition_features(self) -> tuple[str, ...]:
        """The features the recognition templates hold (the task's own; older libraries
        stored none: the hand position)."""
        if self.features:
            return tuple(self.features)
        return tuple(f'{self.hand}_hand/position_{c}' for c in 'xyz')
