"""The skill_server node in its own process over real DDS: learn, list, plan, recognize, execute
and their error paths."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from conftest import wait_for
from geometry_msgs.msg import Pose
from rclpy.action import ActionClient
from trajectory_msgs.msg import JointTrajectory

from lfd_msgs.action import ExecuteTask
from lfd_msgs.srv import LearnTask, ListSkills, PlanSkill, RecognizeTask

from lfd_ros import topics
from lfd_ros.client import call

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'core' / 'skills'))
from synthetic_task import demo, grid_demos, write_bag  # noqa: E402

TRAJ_TOPIC = '/test_skills/joint_trajectory'




def planar_pose(x: float, y: float, yaw: float = 0.0, z: float = 0.0) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = x, y, z
    pose.orientation.w, pose.orientation.z = math.cos(yaw / 2), math.sin(yaw / 2)
    return pose


@functools.cache
def robot_task() -> tuple[object, dict, np.ndarray]:
    """A synthetic task around the default robot's home hand pose (reachable by IK)."""
    from lfd_ros.core.kinematics import Kinematics
    from lfd_ros.core.skills.learning import learn_task
    from lfd_ros.sim.robots import load_robot
    robot = load_robot()
    kin = Kinematics.from_mjcf(str(robot.mjcf_path), ee_frames=dict(robot.ee_site),
                               base_pose=robot.base_pose)
    q = np.zeros(kin.nq)
    for n, v in robot.home.items():
        if n in kin.joint_names:
            q[kin.joint_names.index(n)] = v
    p, o = kin.fk(q, 'right')
    kw = {'home': np.concatenate([p, o]), 'grasp_rel': np.concatenate([[0.0, 0.0, 0.05], o]),
          'place_rel': np.concatenate([[0.0, 0.0, 0.05], o]), 'height': p[2]}
    demos = grid_demos(9, obj_base=(p[0] + 0.06, p[1] + 0.04),
                       goal_base=(p[0] + 0.1, p[1] + 0.14), step=0.02, yaw_step=0.0, **kw)
    return learn_task(demos, n_basis=20), kw, p


PATHS: dict[str, Path] = {}     # the module's files (the server fixture's library)


def position_only(task):  # type: ignore[no-untyped-def]
    """``task`` as ``<name>_xy`` with every task frame position-only (``goal:xy``...)."""
    from dataclasses import replace
    name = f'{task.name}_xy'
    return replace(task, name=name, skills=[
        replace(s, task=name, name=f'{name}/{s.name.split("/", 1)[1]}',
                frame=s.frame if s.frame == 'world' else f'{s.frame}:xy') for s in task.skills])


@pytest.fixture(scope='module')
def server(tmp_path_factory):  # type: ignore[no-untyped-def]
    """One skill_server process and one client node for the whole module."""
    from conftest import NodeProcess
    from rclpy.node import Node

    from lfd_ros.io.skill_store import SkillStore
    tmp_path = tmp_path_factory.mktemp('skill_server')
    task, kw, p = robot_task()
    library = tmp_path / 'lib.db'
    SkillStore(library).save_task(task)
    PATHS['library'] = library
    bags = tmp_path / 'bags'
    from synthetic_demos import write_demo_bag
    for i in range(3):     # bags without an object pose topic: nothing to learn from
        write_demo_bag(bags / 'synthetic' / f'demo_{i}', demo_id=f'demo_{i}', task='synth',
                       duration=4.0, rate=100.0, amp=0.3 + 0.05 * i, freq=0.25 + 0.03 * i)
    for i, d in enumerate(grid_demos(4, task='synth')):     # hand, gripper and object poses
        # a person's recording: no typed parameters, except one 3 cm off (a warning)
        given = None if i != 2 else {
            'object_pose': (np.array(d.parameters['object_pose']) + [0.03, 0, 0, 0, 0, 0, 0]
                            ).tolist()}
        write_bag(bags / 'objects' / f'demo_{i}', d, parameters=given or {})
    proc = NodeProcess([sys.executable, '-m', 'lfd_ros.nodes.skill_server', '--ros-args', '-p',
                        f'library:={library}', '-p', f'bag_roots:=["{bags}"]', '-p',
                        f'trajectory_topic:={TRAJ_TOPIC}', '-p', 'dt:=0.02',
                        '-p', 'execution_enabled:=true'],  # no sim_bridge: allowed
                       tmp_path / 'skill_server.log')
    rclpy.init()
    node = Node('test_skill_server_client')
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    clients = {
        'list': node.create_client(ListSkills, topics.LIST_SKILLS),
        'plan': node.create_client(PlanSkill, topics.PLAN_SKILL),
        'learn': node.create_client(LearnTask, topics.LEARN_TASK),
        'recognize': node.create_client(RecognizeTask, topics.RECOGNIZE_TASK),
    }
    for name, c in clients.items():
        wait_for(lambda c=c: c.service_is_ready() or not proc.alive(), 60, step=spin,
                 what=f'the {name} service')
        assert proc.alive(), proc.output()
    try:
        yield node, clients, proc, task, kw, p
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        code = proc.stop()
    log = proc.log_path.read_text(errors='replace')
    assert code == 0, log                              # SIGINT: a clean exit
    assert 'Traceback' not in log and 'never retrieved' not in log, log


def test_list_plan_and_their_errors(server) -> None:  # type: ignore[no-untyped-def]
    node, clients, proc, task, kw, p = server
    reply = call(node, clients['list'], ListSkills.Request())
    assert reply.success, reply.message
    assert [t.name for t in reply.tasks] == ['stick_grasp']
    assert [s.frame for s in reply.tasks[0].skills][:3] == ['object', 'object', 'goal']
    reply = call(node, clients['list'], ListSkills.Request(task='nope'))
    assert not reply.success and "unknown task 'nope'" in reply.message

    ok = PlanSkill.Request(task='stick_grasp', use_parameters=True)
    ok.parameters.object_pose = planar_pose(p[0] + 0.09, p[1] + 0.07)
    ok.parameters.goal_pose = planar_pose(p[0] + 0.13, p[1] + 0.17)
    reply = call(node, clients['plan'], ok)
    assert reply.success, reply.message
    assert reply.skills == [s.name for s in task.skills]
    assert 'R_ELBOW_P' in reply.trajectory.joint_names
    assert len(reply.trajectory.points) > 100 and len(reply.cartesian_path.poses) > 100
    times = [pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
             for pt in reply.trajectory.points]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))

    cases = [
        (PlanSkill.Request(skill='stick_grasp/09_none'), 'unknown skill'),
        (PlanSkill.Request(), 'exactly one of skill or task'),
        (PlanSkill.Request(skill=task.skills[0].name, goal=[0.1, 0.2, 0.3]),
         'goal has 3 values'),
        (PlanSkill.Request(skill=task.skills[0].name,
                           goal=[0.3, float('nan'), 0.8, 1.0, 0.0, 0.0, 0.0]), 'finite'),
        (PlanSkill.Request(skill=task.skills[0].name,
                           goal=[p[0] + 1.5, p[1], p[2], 1.0, 0.0, 0.0, 0.0]), 'not reachable'),
        (PlanSkill.Request(task='nope'), "unknown task 'nope'"),
        (PlanSkill.Request(skill=task.skills[0].name, duration=float('inf')), 'duration'),
    ]
    bad_state = PlanSkill.Request(skill=task.skills[0].name)
    bad_state.start_state.name = ['R_ELBOW_P', 'R_SHOULDER_P']
    bad_state.start_state.position = [0.1]
    cases.append((bad_state, '2 names but 1 positions'))
    unknown_joint = PlanSkill.Request(skill=task.skills[0].name)
    unknown_joint.start_state.name = ['NO_SUCH_JOINT']
    unknown_joint.start_state.position = [0.1]
    cases.append((unknown_joint, 'NO_SUCH_JOINT'))
    for request, text in cases:
        reply = call(node, clients['plan'], request)
        assert not reply.success and text in reply.message, (text, reply.message)
    assert proc.alive()


def test_learn_and_recognize_and_their_errors(server) -> None:  # type: ignore[no-untyped-def]
    node, clients, proc, task, kw, p = server
    reply = call(node, clients['learn'], LearnTask.Request(folder='objects'), timeout=120)
    assert reply.success, reply.message
    assert reply.task_description.name == 'synth'
    skills = reply.task_description.skills
    # cut by the segmenter, named from the signals, frames from the perceived parameters
    assert 'cut by the segmenter' in reply.message
    assert skills[0].name.endswith('_reach') and skills[-1].name.endswith('_retreat')
    # (a frame may be position-only, 'goal:xy', when the hand's orientation does not follow it)
    assert skills[0].frame.split(':')[0] == 'object' and skills[-1].frame.split(':')[0] == 'goal'
    assert len(reply.warnings) == 1 and 'object_pose is 3.0 cm' in reply.warnings[0]
    assert 'demo_2' in reply.warnings[0] and '1 warning(s)' in reply.message
    # no task name and the library has the bags' task: refused, not silently overwritten
    reply = call(node, clients['learn'], LearnTask.Request(folder='synthetic'), timeout=120)
    assert not reply.success and "already has the bags' task 'synth'" in reply.message
    reply = call(node, clients['learn'], LearnTask.Request(folder='synthetic', task='synth2'),
                 timeout=120)
    assert not reply.success and 'no object pose' in reply.message
    assert 'synthetic/demo_0' in reply.message                      # names the bag
    gt = call(node, clients['learn'], LearnTask.Request(folder='objects', task='synth_gt',
                                                        segmentation='ground_truth'),
              timeout=120)
    assert gt.success and 'ground-truth phases (an evaluation option)' in gt.message
    assert [s.name.split('_', 2)[-1] for s in gt.task_description.skills] == [
        'reach', 'lift', 'transport', 'retreat']
    for request, text in [
            (LearnTask.Request(folder='../etc'), '..'),
            (LearnTask.Request(folder='absent'), 'does not exist in bag root'),
            (LearnTask.Request(), 'bag_paths or a folder'),
            (LearnTask.Request(folder='objects', segmentation='magic'), 'valid')]:
        reply = call(node, clients['learn'], request)
        assert not reply.success and text in reply.message, (text, reply.message)
    listing = call(node, clients['list'], ListSkills.Request())
    assert sorted(t.name for t in listing.tasks) == ['stick_grasp', 'synth', 'synth_gt']

    new = demo((p[0] + 0.09, p[1] + 0.05), 0.0, (p[0] + 0.12, p[1] + 0.16), seed=7, **kw)
    window = new.features[:, :3]
    req = RecognizeTask.Request()
    req.feature_names = ['right_hand/position_x', 'right_hand/position_y',
                         'right_hand/position_z']
    req.window = window.reshape(-1).tolist()
    reply = call(node, clients['recognize'], req)
    assert reply.success, reply.message
    assert reply.known and reply.task == 'stick_grasp' and reply.candidates[0] == 'stick_grasp'
    req.window = (np.random.default_rng(0).normal(size=window.shape) * 2).reshape(-1).tolist()
    reply = call(node, clients['recognize'], req)
    assert reply.success and not reply.known and 'unknown task' in reply.message
    req.window = req.window[:-1]
    reply = call(node, clients['recognize'], req)
    assert not reply.success and 'not a multiple' in reply.message
    reply = call(node, clients['recognize'], RecognizeTask.Request(bag_path='objects/demo_1'))
    assert reply.success, reply.message
    assert reply.candidates[0] in ('synth', 'synth_gt')   # a bag of the task it was learned from
    req.feature_names = ['left_hand/position_x', 'left_hand/position_y', 'left_hand/position_z']
    req.window = window.reshape(-1).tolist()
    reply = call(node, clients['recognize'], req)
    assert not reply.success and 'the features of a task' in reply.message
    reply = call(node, clients['recognize'], RecognizeTask.Request(bag_path='/etc/passwd'))
    assert not reply.success and 'bag roots' in reply.message
    assert proc.alive()


def test_execute_sends_trajectories_feedback_and_cancels(server) -> None:  # type: ignore
    node, clients, proc, task, kw, p = server
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    received: list[JointTrajectory] = []
    node.create_subscription(JointTrajectory, TRAJ_TOPIC, received.append, 10)
    client = ActionClient(node, ExecuteTask, topics.EXECUTE_TASK)
    wait_for(client.server_is_ready, 30, step=spin, what='the execute action')

    def run(goal: ExecuteTask.Goal, feedback: list, *, cancel_after: int = 0):  # type: ignore
        future = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(
            m.feedback))
        wait_for(future.done, 30, step=spin, what='goal acceptance')
        handle = future.result()
        assert handle.accepted
        if cancel_after:
            wait_for(lambda: len(feedback) >= cancel_after, 30, step=spin, what='feedback')
            cf = handle.cancel_goal_async()
            wait_for(cf.done, 30, step=spin, what='cancel reply')
        res = handle.get_result_async()
        wait_for(res.done, 90, step=spin, what='the result')
        return res.result()

    bad = ExecuteTask.Goal(task='nope')
    out = run(bad, [])
    assert not out.result.success and "unknown task 'nope'" in out.result.message
    # position-only frames are defined by the same parameters (object:xy by object_pose)
    from lfd_ros.io.skill_store import SkillStore
    store = SkillStore(PATHS['library'])
    store.save_task(position_only(task))
    xy = ExecuteTask.Goal(task='stick_grasp_xy')
    xy.parameters.object_pose = planar_pose(p[0] + 0.09, p[1] + 0.07)
    out = run(xy, [])
    assert not out.result.success and 'no goal_pose:' in out.result.message, out.result.message
    missing = ExecuteTask.Goal(task='stick_grasp')
    missing.parameters.object_pose = planar_pose(p[0] + 0.09, p[1] + 0.07)
    out = run(missing, [])
    assert not out.result.success and 'goal_pose' in out.result.message
    assert received == []                                # nothing sent for refused goals

    goal = ExecuteTask.Goal(task='stick_grasp', duration_scale=0.5)
    goal.parameters.object_pose = planar_pose(p[0] + 0.09, p[1] + 0.07)
    goal.parameters.goal_pose = planar_pose(p[0] + 0.13, p[1] + 0.17)
    feedback: list = []
    xy.parameters.goal_pose = goal.parameters.goal_pose
    out = run(xy, [])                                   # not refused: planned and sent
    assert 'give it or publish it' not in out.result.message, out.result.message
    assert received, out.result.message
    # its trajectory and then, judged failed, the hold (arm joints only): the result can come
    # before the hold is taken from the topic, so wait for both before the next execution
    wait_for(lambda: len(received) >= 2, 10, step=spin, what='the xy trajectory and hold')
    received.clear()
    store.delete_task('stick_grasp_xy')
    out = run(goal, feedback)
    # no robot here (no joint states, no gripper state): the first skill's end cannot be
    # measured, so the execution is judged failed there -- running out of time is not success
    # (test_skill_server_sim executes with the simulation and succeeds)
    assert not out.result.success, out.result.message
    assert 'not measured' in out.result.message, out.result.message
    assert out.result.skills_executed == 1
    assert list(out.result.skill_names) == [task.skills[0].name]
    assert list(out.result.end_reached) == [False]
    assert list(out.result.gripper_measured) == ['unmeasured']
    assert out.result.position_tolerance > 0 and out.result.orientation_tolerance > 0
    wait_for(lambda: len(received) >= 2, 10, step=spin, what='the trajectory and the hold')
    assert {f.current_skill for f in feedback} == {task.skills[0].name}
    assert feedback[-1].progress > 0.1 and all(0 < f.phase <= 1 for f in feedback)
    assert received[0].joint_names[-1] == 'R_GRIPPER' and len(received[0].points) > 10
    assert len(received[-1].points) == 1                 # the arm told to hold

    # goal switching: the object pose topic moves during the first (object-frame) skill
    from geometry_msgs.msg import PoseStamped
    pub = node.create_publisher(PoseStamped, topics.OBJECT_POSE, 10)
    moved = PoseStamped()
    moved.pose = planar_pose(p[0] + 0.09, p[1] + 0.07)
    wait_for(lambda: pub.get_subscription_count() > 0, 10, step=spin, what='a subscriber')
    for _ in range(3):
        pub.publish(moved)
        spin()
    received.clear()
    switch = ExecuteTask.Goal(task='stick_grasp', duration_scale=1.0,
                              use_current_object_pose=True)
    switch.parameters.goal_pose = planar_pose(p[0] + 0.13, p[1] + 0.17)
    future = client.send_goal_async(switch)
    wait_for(future.done, 30, step=spin, what='goal acceptance')
    wait_for(lambda: len(received) >= 1, 30, step=spin, what='the first trajectory')
    moved.pose = planar_pose(p[0] + 0.11, p[1] + 0.05)
    for _ in range(5):
        pub.publish(moved)
        spin()
    res = future.result().get_result_async()
    wait_for(res.done, 90, step=spin, what='the result')
    assert not res.result().result.success                # judged: nothing measured
    assert f'goal switched in {task.skills[0].name}' in proc.output()
    assert len(received) >= 2                            # the re-planned rest was sent

    received.clear()
    feedback = []
    out = run(goal, feedback, cancel_after=3)
    assert not out.result.success and 'cancelled' in out.result.message
    wait_for(lambda: len(received) >= 2, 10, step=spin, what='the hold trajectory')
    assert len(received[-1].points) == 1                 # the arm holds where it is
    assert proc.alive()


def test_learning_uses_the_feature_selection(server) -> None:  # type: ignore[no-untyped-def]
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from lfd_msgs.msg import FeatureSelection
    node, clients, proc, task, kw, p = server
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    pub = node.create_publisher(FeatureSelection, topics.FEATURE_SELECTION, QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
        reliability=ReliabilityPolicy.RELIABLE))
    sel = ['right_hand/position_z', 'right_hand/gripper_opening', 'object/position_z']
    pub.publish(FeatureSelection(task='synth_sel', features=sel))
    wait_for(lambda: "feature selection for task 'synth_sel'" in proc.output(), 30, step=spin,
             what='the selection at the skill server')
    reply = call(node, clients['learn'], LearnTask.Request(folder='objects', task='synth_sel'),
                 timeout=120)
    assert reply.success, reply.message
    assert list(reply.task_description.features) == sel
    assert f'features from {topics.FEATURE_SELECTION}' in reply.message
    # recognition compares the task's own features: a window of them, named
    d = grid_demos(4)[3]
    req = RecognizeTask.Request(feature_names=['object/position_z'] + sel[:2])
    req.window = np.column_stack([d.column(n) for n in req.feature_names]).reshape(-1).tolist()
    reply = call(node, clients['recognize'], req)
    assert reply.success and reply.candidates == ['synth_sel'], reply.message
    # the request's features win over the topic
    reply = call(node, clients['learn'], LearnTask.Request(
        folder='objects', task='synth_sel', features=['right_hand/position_x']), timeout=120)
    assert reply.success and list(reply.task_description.features) == [
        'right_hand/position_x'] and 'features from the request' in reply.message
    assert proc.alive()
