"""Malformed messages for every input topic of the planner, serialized (seeded; for the message
fuzz test and the benchmark of the command stream under them).

:func:`cases` returns :class:`Case` tuples: the input role (``goal``, ``waypoints``,
``ee_goal``, ``ee_path``, ``joint_states``), the CDR bytes to publish, what the planner must do
(``'refused'``: a rejection on ``/diagnostics``; ``'either'``: a rejection or a plan) and a
label. Every field type is covered: NaN/inf, empty, mismatched lengths, unknown and duplicate
names, counts at and past every limit of :mod:`.inbound` and ``max_points``, long strings,
negative and huge times, and random bytes. Built once, before any timing: the largest are a few
MB. :func:`feed` publishes them on a live graph through a
:class:`~trajectory_planner.ros.graph.Client` and waits for each outcome.
"""

import array
from collections import namedtuple

import numpy as np
from builtin_interfaces.msg import Duration, Time
from control_msgs.msg import JointTrajectoryControllerState
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..cdr import encode_joint_trajectory
from .inbound import MAX_NAMES, MAX_STRING

Case = namedtuple('Case', 'what data expect label')
Outcome = namedtuple('Outcome', 'case sent answer')
Outcome.__doc__ = ('A case fed to the planner: the client clock when it was sent (s) and the '
                   "rejection message, 'planned', or None (not answered: lost on the way).")
ROLES = ('goal', 'waypoints', 'ee_goal', 'ee_path', 'joint_states')
#: Inputs only a planner with a controller (execution: action or topic) subscribes.
CONTROLLER_ROLES = ('controller_state',)
NAN, INF = float('nan'), float('inf')


def _f(values):
    return array.array('d', np.asarray(values, dtype=float).tobytes())


def _js(names, q, qd=(), stamp=None, frame_id=''):
    m = JointState(name=list(names), position=_f(q), velocity=_f(qd))
    m.header.frame_id = frame_id
    if stamp is not None:
        m.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    return serialize_message(m)


def _wp(names, rows, times=None, qd=None, frame_id=''):
    m = JointTrajectory(joint_names=list(names))
    m.header.frame_id = frame_id
    for i, q in enumerate(rows):
        sec, ns = (0, 0) if times is None else times[i]
        pt = JointTrajectoryPoint(positions=_f(q), time_from_start=Duration(sec=sec, nanosec=ns))
        if qd is not None:
            pt.velocities = _f(qd[i])
        m.points.append(pt)
    return serialize_message(m)


def _pose(p, quat=(0.0, 0.0, 0.0, 0.0), frame_id='base_link'):
    m = PoseStamped()
    m.header.frame_id = frame_id
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(x) for x in p)
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = (float(x) for x in quat)
    return m


def _path(poses):
    m = Path()
    m.header.frame_id = 'base_link'
    m.poses = poses
    return serialize_message(m)


def _state(names, q, frame_id=''):
    m = JointTrajectoryControllerState(joint_names=list(names))
    m.header.frame_id = frame_id
    m.reference.positions = _f(q)
    return serialize_message(m)


def cases(names, q_home, reach_point, max_points=1000, seed=0, roles=ROLES):
    """The fuzz cases on ``roles`` (:data:`ROLES`, :data:`CONTROLLER_ROLES`) for a robot with
    joint ``names``, at rest near ``q_home`` (inside its limits), ``reach_point`` a reachable
    end-effector position (m), ``max_points`` the planner's parameter."""
    rng = np.random.default_rng(seed)
    n = len(names)
    q = np.asarray(q_home, dtype=float)
    near = q + 0.01 * rng.uniform(-1, 1, n)
    out = []

    def add(what, data, expect, label):
        if what in roles:
            out.append(Case(what, bytes(data), expect, label))

    long_name = 'j' * (MAX_STRING - 1)          # with its terminator: MAX_STRING bytes
    over_name = 'j' * MAX_STRING
    many = [f'joint_{i}' for i in range(MAX_NAMES)]
    for what in ('goal', 'joint_states'):
        add(what, _js(names, [NAN] + [0.0] * (n - 1)), 'refused', 'NaN position')
        add(what, _js(names, [INF] * n), 'refused', 'inf position')
        add(what, _js(names, near, [-INF] * n), 'refused', '-inf velocity')
        add(what, _js([], []), 'refused', 'empty')
        add(what, _js(names, near[:-1]), 'refused', 'fewer positions than names')
        add(what, _js(names, near, [0.0] * (n + 2)), 'refused', 'more velocities than names')
        add(what, _js(['a%d' % i for i in range(n)], near), 'refused', 'unknown names')
        add(what, _js([names[0]] * n, near), 'refused', 'duplicate names')
        add(what, _js(many, np.zeros(MAX_NAMES)), 'refused', f'{MAX_NAMES} names (at MAX_NAMES)')
        add(what, _js(many + ['x'], np.zeros(MAX_NAMES + 1)), 'refused', 'MAX_NAMES + 1 names')
        add(what, _js(list(names[:-1]) + [long_name], near), 'refused', 'name at MAX_STRING')
        add(what, _js(list(names[:-1]) + [over_name], near), 'refused', 'name past MAX_STRING')
        add(what, _js(names, near, frame_id='f' * 2_000_000), 'refused', '2 MB frame_id')
        add(what, _js(names, rng.uniform(-1, 1, 2000)), 'refused', '2000 positions')
        add(what, _js(names, np.zeros(1_000_000)), 'refused', '1e6 positions')
        add(what, _js([f'n{i}' for i in range(200_000)], []), 'refused', '200k names')
    add('goal', _js(names, near, stamp=(-2**31, 0)), 'either', 'negative stamp, valid goal')
    add('goal', _js(names, q + 100.0), 'refused', 'positions far outside the limits')
    add('joint_states', _js(names, q + 1.0, stamp=(2**31 - 1, 999_999_999)), 'refused',
        'a jump, huge stamp')

    three = [near, near + 0.01, near + 0.02]
    add('waypoints', _wp(names, [near, [NAN] * n]), 'refused', 'NaN position')
    add('waypoints', _wp(names, three, qd=[[0.0] * n, [INF] * n, [0.0] * n]), 'refused',
        'inf velocity')
    add('waypoints', _wp(names, []), 'refused', 'no points')
    add('waypoints', _wp([], three), 'refused', 'no names')
    add('waypoints', _wp(names, [near, near[:-1]]), 'refused', 'short point')
    add('waypoints', _wp(names, three, qd=[[0.0] * (n + 1)] * 3), 'refused', 'long velocities')
    add('waypoints', _wp(names, three, times=[(1, 0), (-5, 0), (2, 0)]), 'refused',
        'negative time')
    add('waypoints', _wp(names, [near], times=[(2**31 - 1, 999_999_999)]), 'refused',
        'time 2^31 s')
    add('waypoints', _wp(names, three, times=[(1, 0), (3, 0), (2, 0)]), 'refused',
        'times not increasing')
    add('waypoints', _wp(many + ['x'], three), 'refused', 'MAX_NAMES + 1 names')
    add('waypoints', _wp(list(names[:-1]) + [over_name], three), 'refused',
        'name past MAX_STRING')
    add('waypoints', _wp(names, three, frame_id='f' * MAX_STRING), 'refused',
        'frame_id past MAX_STRING')
    t = np.linspace(0.0, 10.0, max_points)
    rows = near + 0.001 * np.sin(t)[:, None]
    rows[-1, 0] = NAN
    add('waypoints', encode_joint_trajectory(names, t, rows), 'refused',
        f'{max_points} points (at max_points), NaN in the last')
    t = np.linspace(0.0, 10.0, max_points + 1)
    add('waypoints', encode_joint_trajectory(names, t, near + 0 * t[:, None]), 'refused',
        'max_points + 1 points')
    t = np.linspace(0.0, 100.0, 100_000)
    add('waypoints', encode_joint_trajectory(names, t, near + 0 * t[:, None]), 'refused',
        '100k points')
    t = np.zeros(80_000)
    add('waypoints', encode_joint_trajectory([], t, np.zeros((t.size, 0))), 'refused',
        '80k empty points (under the byte limit)')
    add('waypoints', _wp(names, three, times=[(1, 0), (2, 0), (3, 0)]), 'either', 'valid')

    p = np.asarray(reach_point, dtype=float)
    add('ee_goal', serialize_message(_pose([NAN, 0, 0])), 'refused', 'NaN position')
    add('ee_goal', serialize_message(_pose(p, [INF, 0, 0, 1])), 'refused', 'inf quaternion')
    add('ee_goal', serialize_message(_pose(p, [0.3, 0.3, 0.3, 0.3])), 'refused',
        'quaternion not unit')
    add('ee_goal', serialize_message(_pose([50.0, 0, 0])), 'refused', 'out of reach')
    add('ee_goal', serialize_message(_pose(p, frame_id='f' * 300)), 'refused',
        'frame_id past MAX_STRING')
    add('ee_goal', serialize_message(_pose(p, frame_id='f' * 3_000_000)), 'refused',
        '3 MB frame_id')
    add('ee_path', _path([]), 'refused', 'no poses')
    add('ee_path', _path([_pose(p), _pose([NAN, 0, 0])]), 'refused', 'NaN pose')
    add('ee_path', _path([_pose(p), _pose([40.0, 0, 0])]), 'refused', 'out of reach')
    poses = [_pose(p + [0.0, 0.0, 1e-4 * i]) for i in range(max_points)]
    poses[-1] = _pose([NAN, 0, 0])
    add('ee_path', _path(poses), 'refused', f'{max_points} poses (at max_points), NaN last')
    add('ee_path', _path(poses + [_pose(p)]), 'refused', 'max_points + 1 poses')
    add('ee_path', _path([_pose(p, frame_id='f' * 100_000)] * 30), 'refused',
        'poses with 100 kB frame_ids')

    add('controller_state', _state(names, [NAN] * n), 'refused', 'NaN reference')
    add('controller_state', _state(names, near[:-1]), 'refused', 'short reference')
    add('controller_state', _state(list(reversed(names)), near), 'refused', 'names reordered')
    add('controller_state', _state(many, np.zeros(MAX_NAMES)), 'refused',
        f'{MAX_NAMES} names (at MAX_NAMES)')
    add('controller_state', _state(many + ['x'], near), 'refused', 'MAX_NAMES + 1 names')
    add('controller_state', _state(list(names[:-1]) + [over_name], near), 'refused',
        'name past MAX_STRING')
    add('controller_state', _state(names, near, frame_id='f' * 40_000), 'refused',
        '40 kB frame_id')

    valid = {'goal': _js(names, near), 'waypoints': _wp(names, three),
             'ee_goal': serialize_message(_pose(p)), 'ee_path': _path([_pose(p)] * 2),
             'joint_states': _js(names, near), 'controller_state': _state(names, near)}
    for i, what in enumerate(ROLES + CONTROLLER_ROLES):
        for k, size in enumerate((1, 3, 4 + 7 * i, 40 + 13 * i, 1000 + 17 * i,
                                  3_000_000 + 1000 * i)):
            junk = rng.integers(0, 256, size, dtype=np.uint8).tobytes()
            if k % 2:                  # a valid encapsulation header, then garbage
                junk = b'\x00\x01\x00\x00' + junk
            add(what, junk, 'refused', f'{len(junk)} random bytes')
        data = valid[what]
        add(what, data[:len(data) // 2 + 1], 'refused', 'truncated')
        add(what, data[:12] + b'\xff\xff\xff\x7f' + data[16:], 'refused',
            'frame_id length 2^31-1')
    return out


#: joint_states and controller_state are best effort (sensor data QoS): DDS may drop a message
#: of more than a few fragments on the way, so a larger one is refused or lost.
LOSSY = ('joint_states', 'controller_state')
LOSSY_BYTES = 60_000


def _answer(client, what, n_diag, n_plan, expect):
    for _, st in client.statuses(n_diag, what):
        if st.message.startswith('rejected'):
            return st.message
    if expect == 'either' and len(client.msgs['planned_trajectory']) > n_plan:
        return 'planned'
    return None


def feed(client, publishers, cases, timeout=10.0, lossy_timeout=2.0, spacing=0.55):
    """Publish every case on ``publishers[case.what]`` and wait (at most ``timeout`` s, or
    ``lossy_timeout`` for a best-effort input over LOSSY_BYTES) for its rejection on
    /diagnostics (or a plan when it may be planned); returns the :data:`Outcome` of each, in
    the order sent.

    Each topic gets its next case ``spacing`` s after the previous one was answered, the topics
    interleaved (the next case is that of the topic free first): the planner's diagnostics drop
    a report identical to one of the last 0.5 s, and two malformed messages can have the same
    reason. A smaller case on a best-effort input is published again every ``spacing`` s until
    answered: the planner keeps only the last few samples of such a topic, and one among
    sim_arm's can be lost or overwritten on a loaded machine."""
    queues = {}
    for case in cases:
        queues.setdefault(case.what, []).append(case)
    free = dict.fromkeys(queues, -1.0)
    out = []
    while any(queues.values()):
        what = min((w for w in queues if queues[w]), key=free.get)
        case = queues[what].pop(0)
        wait = free[what] - client.now()
        if wait > 0:
            client.spin(wait)
        n_diag, n_plan = len(client.msgs['diagnostics']), len(client.msgs['planned_trajectory'])
        lossy = what in LOSSY and len(case.data) > LOSSY_BYTES
        resend = what in LOSSY and not lossy
        sent = client.now()
        deadline = sent + (lossy_timeout if lossy else timeout)
        answer = None
        while answer is None and client.now() < deadline:
            publishers[what].publish(case.data)
            answer = client.wait(lambda c=case, a=n_diag, b=n_plan: _answer(
                client, c.what, a, b, c.expect),
                min(spacing, deadline - client.now()) if resend else deadline - client.now())
        free[what] = client.now() + spacing
        out.append(Outcome(case, sent, answer or None))
    return out
