"""The skill server's services: LearnTask, ListSkills, PlanSkill and RecognizeTask.

Each ``*_callback(server, request, response)`` validates the request first (the limits of its
``.srv``, :mod:`lfd_ros.core.validation`), calls the core (:mod:`lfd_ros.core.skills`) and the
library (:class:`lfd_ros.io.skill_store.SkillStore`) and fills the response; an
:class:`~lfd_ros.errors.LfdError` (and a ``ValueError``) is answered as ``success=false`` with
its message, any other error as ``success=false`` naming it (logged). The request helpers
(:func:`start_configuration`, :func:`request_parameters`, :func:`recognition_window`,
:func:`learned_message`) read message attributes only and build no message.

Learning and recognition use the feature selection: the latest ``/lfd/feature_selection``
(transient local, from the feature scorer) of the task, unless the LearnTask request names
features; it decides which hand the task is about (unless ``hand`` is set), which features the
segments are matched on, and the recognition templates (stored with the task; a RecognizeTask
window is compared on each task's own features).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from lfd_msgs.msg import SkillDescription, TaskDescription

from lfd_ros import topics
from lfd_ros.core import validation as val
from lfd_ros.core.skills.chain import chain_plans
from lfd_ros.core.skills.learning import learn_task
from lfd_ros.core.skills.recognition import TaskRecognizer
from lfd_ros.errors import LfdError
from lfd_ros.io.paths import resolve_in_roots
from lfd_ros.nodes import conversions as conv

if TYPE_CHECKING:
    from pathlib import Path

    from lfd_ros.core.skills.task import Task
    from lfd_ros.nodes.skill_server import SkillServerNode

RequestError = val.RequestError     # a request the skill server refuses (the message says why)
_log_error = lambda node: node.get_logger().error  # noqa: E731 - unexpected errors, logged


def load_task(server: SkillServerNode, name: str) -> Task:
    """The library's task ``name``."""
    if not name:
        raise RequestError('no task named: give a task')
    return server.store.load_task(name)


def learning_features(server: SkillServerNode, request: Any, task: str
                      ) -> tuple[tuple[str, ...], str]:
    """The features to learn ``task`` with, and where they came from: the request's, else the
    latest feature selection of the task (or of no task), else none (the hand position)."""
    given = tuple(getattr(request, 'features', ()) or ())
    if given:
        return given, 'the request'
    with server.lock:
        sel = server.selections.get(task) or server.selections.get('')
    if sel:
        return sel, f'{topics.FEATURE_SELECTION} of {task!r}'
    return (), 'no feature selection: the hand position'


def start_configuration(start: Any, joint_names: Sequence[str],
                        current: Callable[[], np.ndarray]) -> np.ndarray:
    """The configuration ``current()`` (``joint_names`` order; read once the request is
    valid) with the joints a ``sensor_msgs/JointState`` ``start`` names set to its positions
    (``current()`` itself when it names none).

    Raises:
        RequestError: too many names, names and positions of different counts, a joint
            the robot lacks, a non-finite position.
    """
    if not start.name and not start.position:
        return current()
    val.check_count(len(start.name), 'start_state names', val.TRAJECTORY_JOINTS_MAX)
    if len(start.name) != len(start.position):
        raise RequestError(f'start_state has {len(start.name)} names but '
                           f'{len(start.position)} positions')
    unknown = [n for n in start.name if n not in joint_names]
    if unknown:
        raise RequestError(f'start_state names joints the robot lacks: {unknown[:5]}')
    q = current()
    for n, v in zip(start.name, start.position, strict=False):
        if not np.isfinite(v):
            raise RequestError(f'start_state position of {n} is not finite')
        q[list(joint_names).index(n)] = float(v)
    return q


def request_parameters(msg: Any, current: Callable[[], Mapping[str, np.ndarray | None]], *,
                       use_current: bool = False) -> dict[str, list[float]]:
    """The task parameters of ``msg`` (``lfd_msgs/TaskParameters``: the poses set in it), and
    the ``current()`` (perceived) poses it does not give, when ``use_current`` or it gives
    none.

    Raises:
        RequestError: a pose with non-finite values.
    """
    params: dict[str, list[float]] = {}
    for key, pose in (('object_pose', msg.object_pose), ('goal_pose', msg.goal_pose)):
        if conv.pose_is_set(pose):
            arr = conv.pose_to_array(pose)
            if not np.all(np.isfinite(arr)):
                raise RequestError(f'{key} has non-finite values')
            if np.linalg.norm(arr[3:]) < 1e-9:
                arr[3:] = [1.0, 0.0, 0.0, 0.0]   # planar x, y given without orientation
            params[key] = arr.tolist()
    for key, value in current().items():
        if key not in params and value is not None and (use_current or not params):
            params[key] = value.tolist()
    return params


def learned_message(task: Task, source: str, default_hand: str) -> str:
    """LearnTask's message on success: what was learned, how it was cut, from which features."""
    cut = ('at the ground-truth phases (an evaluation option)'
           if task.skills[0].segmentation == 'ground_truth' else
           'by the segmenter' if task.skills[0].segmentation == 'bocpd' else
           'at the given changepoints')
    frames = ', '.join(f'{s.name.rsplit("/", 1)[-1]}[{s.frame}]' for s in task.skills)
    message = (f'learned task {task.name!r}: {len(task.skills)} skills from '
               f'{task.n_demonstrations} demonstrations, cut {cut}; {task.hand} hand; '
               f'features from {source}; frames {frames}')
    if task.hand != default_hand:
        message += (f'; the skills drive the {task.hand} hand (planned and '
                    f'executed for it; the hand parameter says {default_hand})')
    if task.warnings:
        message += f'; {len(task.warnings)} warning(s): ' + '; '.join(task.warnings)
    return message


def _learn_request(server: SkillServerNode, request: Any) -> tuple[Any, int, str]:
    """The validated LearnTask request: its bags (paths or a folder inside ``bag_roots``),
    ``n_basis`` and segmentation."""
    from lfd_ros.core.skills.learning import SEGMENTATIONS
    # the limits of LearnTask.srv, checked before anything is read or allocated
    val.check_name(request.task, 'task', allow_empty=True)
    bag_paths = val.check_paths(list(request.bag_paths))
    val.check_path(request.folder, 'folder')
    val.check_features(list(request.features))
    n_basis = int(request.n_basis) or server.n_basis
    val.check_count(n_basis, 'n_basis', val.N_BASIS_MAX, min_count=2)
    segmentation = str(getattr(request, 'segmentation', '') or server.segmentation)
    val.check_choice(segmentation, 'segmentation', SEGMENTATIONS)
    if bag_paths and request.folder:
        raise RequestError('give bag_paths or a folder, not both')
    if bag_paths:
        paths: Any = [resolve_in_roots(p, server.roots) for p in bag_paths]
    elif request.folder:
        paths = resolve_in_roots(request.folder, server.roots)
    else:
        raise RequestError('give bag_paths or a folder of demonstration bags')
    return paths, n_basis, segmentation


@val.answer_errors(_log_error)
def learn_callback(server: SkillServerNode, request: Any, response: Any) -> Any:
    """LearnTask: learn a task from demonstration bags and store it in the library."""
    try:
        from lfd_ros.io.demos import load_task
        paths, n_basis, segmentation = _learn_request(server, request)
        demos = load_task(paths, rate=server.rate)
        name = request.task or val.check_name(demos[0].task, "the bags' task name")
        if not request.task and name in server.store.task_names():
            raise RequestError(
                f"no task name given and the library already has the bags' task {name!r}: "
                f'name the task (task={name!r} replaces it)')
        features, source = learning_features(server, request, name)
        task = learn_task(demos, task=request.task or None, n_basis=n_basis,
                          hand=server.learn_hand, segmentation=segmentation,
                          features=features, object_topics=server.object_topics,
                          tolerance=server.annotation_tolerance)
        server.store.save_task(task)
        response.task_description = conv.task_description(task, TaskDescription,
                                                          SkillDescription)
        if hasattr(response, 'warnings'):
            response.warnings = list(task.warnings)
        response.success = True
        response.message = learned_message(task, source, server.hand)
    except (LfdError, ValueError) as err:
        response.success = False
        response.message = str(err)
    return response


@val.answer_errors(_log_error)
def list_callback(server: SkillServerNode, request: Any, response: Any) -> Any:
    """ListSkills: the library's tasks (or the one named), with its corrupted rows."""
    try:
        val.check_name(request.task, 'task', allow_empty=True)
        tasks = server.store.list_tasks(request.task)
        if request.task and not tasks:
            raise RequestError(f'unknown task {request.task!r}; the library has '
                               f'{server.store.task_names() or "no tasks"}')
        response.tasks = [conv.task_description(t, TaskDescription, SkillDescription)
                          for t in tasks]
        problems = server.store.problems()
        response.success = True
        response.message = f'{len(tasks)} task(s)' + (
            f'; {len(problems)} corrupted row(s): {"; ".join(problems)}' if problems else '')
    except LfdError as err:
        response.success = False
        response.message = str(err)
    return response


def _check_plan_request(request: Any) -> None:
    """The limits of PlanSkill.srv, checked before anything is planned."""
    if bool(request.skill) == bool(request.task):
        raise RequestError('give exactly one of skill or task')
    if request.task:
        val.check_name(request.task, 'task')
    else:
        val.check_skill_name(request.skill)
    val.check_number(request.duration, 'duration (s)', lo=0.0, hi=val.DURATION_MAX)
    val.check_number(request.dt, 'dt (s)', lo=val.DT_MIN, hi=val.DT_MAX, zero_ok=True)
    val.check_count(int(request.seg_length), 'seg_length', val.SAMPLES_MAX)
    val.check_count(len(request.goal), 'goal values', val.GOAL_VALUES_MAX)
    val.check_finite(request.goal, 'goal')


def _plans(server: SkillServerNode, request: Any) -> list[Any]:
    """The plans of a validated PlanSkill request: the task's skills, or the one skill."""
    q0 = start_configuration(request.start_state, server.model.kin.joint_names,
                             server.current_q)
    goal = list(request.goal) or None
    params = (request_parameters(request.parameters, server.perceived_poses)
              if request.use_parameters else None)
    if request.use_parameters and not params:
        raise RequestError('use_parameters is set but no object or goal pose is '
                           'given or known from the topics')
    if request.task:
        task = load_task(server, request.task)
        if goal is not None:
            raise RequestError('an explicit goal applies to one skill, not a task')
        server.model.check_plan_size([float(s.duration) for s in task.skills],
                                     server.plan_dt, f'task {task.name!r}')
        return list(server.model.planner_for(task.hand).plan_task(task, q0, parameters=params))
    skill = server.store.find_skill(request.skill)
    if goal is not None and len(goal) != len(skill.dimensions):
        raise RequestError(f'goal has {len(goal)} values, skill '
                           f'{skill.name!r} has {len(skill.dimensions)} '
                           f'({" ".join(skill.dimensions)})')
    server.model.check_plan_size([float(request.duration or skill.duration)],
                                 float(request.dt or server.plan_dt), f'skill {skill.name!r}')
    return [server.model.planner_for(skill.hand).plan_skill(
        skill, q0, parameters=params, goal=goal, duration=request.duration,
        dt=request.dt, max_samples=int(request.seg_length))]


@val.answer_errors(_log_error)
def plan_callback(server: SkillServerNode, request: Any, response: Any) -> Any:
    """PlanSkill: a skill or a task planned -> one JointTrajectory and the Cartesian path."""
    try:
        _check_plan_request(request)
        plans = _plans(server, request)
        server.model.check_safety(plans)
        merged = chain_plans(plans)
        response.trajectory = server.trajectory_msg(merged)
        response.cartesian_path = server.path_msg(plans)
        response.skills = [pl.skill.name for pl in plans]
        response.success = True
        response.message = f'planned {len(plans)} skill(s), ' \
                           f'{len(response.trajectory.points)} points, ' \
                           f'{merged.joints.t[-1]:.2f} s'
    except (LfdError, ValueError) as err:
        response.success = False
        response.message = str(err)
    return response


def recognition_window(request: Any, own: Mapping[str, Sequence[str]], roots: list[Path],
                       rate: float) -> tuple[np.ndarray, list[str]]:
    """The window a RecognizeTask request compares, ``(n_samples, n_features)``, and its
    feature names: the bag's features the tasks compare (``own``: each task's), or the
    request's window (row-major) with its feature names, which must hold a task's features."""
    if request.bag_path:
        from lfd_ros.io.demos import load_demonstration
        demo = load_demonstration(resolve_in_roots(request.bag_path, roots), rate=rate)
        names = sorted({f for fs in own.values() for f in fs if demo.has(f)})
        if not names:
            raise RequestError(f'the bag {request.bag_path} has none of the features '
                               f'the tasks compare ({sorted(own)})')
        return np.column_stack([demo.column(n) for n in names]), names
    n_f = len(request.feature_names)
    if n_f == 0 or len(request.window) == 0 or len(request.window) % n_f:
        raise RequestError(f'window has {len(request.window)} values, not a '
                           f'multiple of its {n_f} feature names')
    window = np.asarray(request.window, dtype=float).reshape(-1, n_f)
    names = list(request.feature_names)
    if not any(all(f in names for f in fs) for fs in own.values()):
        raise RequestError(
            f'the window must hold the features of a task: got {names[:6]}, the '
            f'tasks compare ' + '; '.join(f'{n}: {list(fs)[:6]}' for n, fs in own.items()))
    return window, names


def _check_recognize_request(request: Any) -> None:
    """The limits of RecognizeTask.srv."""
    val.check_path(request.bag_path, 'bag_path')
    val.check_number(request.threshold, 'threshold', lo=0.0, hi=1.0)
    val.check_features(list(request.feature_names), 'feature_names')
    val.check_count(len(request.window), 'window values', val.WINDOW_VALUES_MAX)
    if len(request.window):
        val.check_finite(request.window, 'window')


@val.answer_errors(_log_error)
def recognize_callback(server: SkillServerNode, request: Any, response: Any) -> Any:
    """RecognizeTask: which library task a bag or a live window shows (or none)."""
    try:
        _check_recognize_request(request)
        threshold = request.threshold or server.threshold
        store = server.store
        tasks = {n: store.load_task(n) for n in store.task_names()
                 if not any(p.startswith(f'{n}:') for p in store.problems())}
        if not tasks:
            raise RequestError('the skill library has no tasks to recognize')
        own = {n: t.recognition_features() for n, t in tasks.items()}
        window, names = recognition_window(request, own, server.roots, server.rate)
        rec = TaskRecognizer(threshold=threshold).fit(
            {n: t.templates for n, t in tasks.items()}, own)
        best, conf, scores = rec.predict(window, names)
        response.known = best is not None
        response.task = best or ''
        response.confidence = conf
        order = sorted(scores, key=scores.__getitem__)
        response.candidates = order
        response.scores = [float(scores[n]) for n in order]
        response.success = True
        response.message = (f'recognized {best!r} (confidence {conf:.2f})' if best else
                            f'unknown task: best {order[0]!r} with confidence {conf:.2f} '
                            f'< {threshold}')
    except (LfdError, ValueError) as err:
        response.success = False
        response.message = str(err)
    return response
