"""``trajectory-planner plot BAG [-o PNG]``: the figures of a recorded run.

One PNG (matplotlib, Agg backend): for every joint q, qd and qdd over time, commanded
(``joint_command``, or when the run has none the controller's reference on
``<controller>/controller_state``) against actual (``joint_states``; the actual qdd is the
finite difference of the measured qd), the tracking error q_cmd - q, and the end-effector path
in x/y: commanded (FK of ``joint_command``, with ``--robot``) and actual (``ee_pose``, else FK of
``joint_states``). No running ROS graph is needed; messages are decoded by
:mod:`trajectory_planner.cdr`.

:func:`load_run` and :func:`tracking` are also used by ``demo`` for its summary.
"""

import sys
from collections import namedtuple

import numpy as np

from ..cdr import (
    decode_controller_state,
    decode_joint_state,
    decode_joint_trajectory,
    decode_pose_stamped,
)

Run = namedtuple('Run', 'joint_names cmd_t cmd_q cmd_qd cmd_qdd js_t js_q js_qd ee_t ee_xyz '
                        'plans t0')
Run.__doc__ = """Arrays of a recorded run; times in s since ``t0`` (the first message's stamp).

cmd_*: joint_command setpoints (N, n); js_*: joint_states (M, n) (js_qd NaN when not given);
ee_xyz: ee_pose positions (K, 3); plans: list of (stamp s, duration s, points) of
planned_trajectory messages; columns follow ``joint_names`` (the first joint_states' order).
"""


# the topics load_run reads and the message type each must have
_TOPICS = {'joint_states': ('sensor_msgs/msg/JointState', decode_joint_state),
           'joint_command': ('trajectory_msgs/msg/JointTrajectory', decode_joint_trajectory),
           'planned_trajectory': ('trajectory_msgs/msg/JointTrajectory', decode_joint_trajectory),
           'ee_pose': ('geometry_msgs/msg/PoseStamped', decode_pose_stamped),
           'controller_state': ('control_msgs/msg/JointTrajectoryControllerState',
                                decode_controller_state)}


def _stamp(msg, fallback_ns):
    return msg.stamp if msg.stamp > 0 else fallback_ns * 1e-9


def _ordered(names, values, order):
    idx = {n: i for i, n in enumerate(names)}
    vals = np.asarray(values, dtype=float)
    if len(vals) != len(names):
        return None
    try:
        return vals[[idx[n] for n in order]]
    except KeyError:
        return None


def load_run(path):
    """Read a bag into a :data:`Run` (raises ValueError when it has no joint_states)."""
    from ..bag import read_messages

    names = None
    cmd, js, ee, plans, ref = [], [], [], [], []
    for m in read_messages(path):
        topic = m.topic.rsplit('/', 1)[-1]
        type_name, decode = _TOPICS.get(topic, (None, None))
        if m.type_name != type_name:
            continue
        msg = decode(m.data)
        t = _stamp(msg, m.log_time)
        if topic == 'joint_states':
            if names is None:
                names = list(msg.name)
            q = _ordered(msg.name, msg.position, names)
            if q is None:
                continue
            qd = _ordered(msg.name, msg.velocity, names) if len(msg.velocity) else None
            js.append((t, q, np.full(len(names), np.nan) if qd is None else qd))
        elif topic in ('joint_command', 'controller_state') and len(msg.points) == 1:
            p = msg.points[0]
            (cmd if topic == 'joint_command' else ref).append(
                (t, list(msg.joint_names), p.positions, p.velocities, p.accelerations))
        elif topic == 'ee_pose':
            ee.append((t, tuple(msg.position)))
        elif topic == 'planned_trajectory' and len(msg.points):
            plans.append((t, msg.points[-1].time_from_start, len(msg.points)))
    if names is None:
        raise ValueError(f'{path}: no joint_states in this bag; nothing to plot')
    n = len(names)
    rows = []
    for t, cn, q, qd, qdd in (cmd or ref):     # the stream's setpoints, else the reference
        q = _ordered(cn, q, names)
        if q is None:
            continue
        qd = _ordered(cn, qd, names) if len(qd) else np.zeros(n)
        qdd = _ordered(cn, qdd, names) if len(qdd) else np.zeros(n)
        rows.append((t, q, qd if qd is not None else np.zeros(n),
                     qdd if qdd is not None else np.zeros(n)))
    t0 = min([r[0] for r in js] + [r[0] for r in rows])
    js.sort(key=lambda r: r[0])
    rows.sort(key=lambda r: r[0])
    ee.sort(key=lambda r: r[0])

    def col(seq, i, width):
        return np.array([r[i] for r in seq], dtype=float).reshape(len(seq), width)
    return Run(names, col(rows, 0, 1).ravel() - t0, col(rows, 1, n), col(rows, 2, n),
               col(rows, 3, n), col(js, 0, 1).ravel() - t0, col(js, 1, n), col(js, 2, n),
               col(ee, 0, 1).ravel() - t0, col(ee, 1, 3),
               [(s - t0, d, k) for s, d, k in plans], t0)


def tracking(run):
    """Tracking error q_cmd(t) - q(t) at the joint_states times inside the commanded span.

    q_cmd(t) continues the latest setpoint (q_k, qd_k, qdd_k, stamped t_k) to t:
    q_k + qd_k (t - t_k) + qdd_k (t - t_k)^2 / 2, i.e. the planned trajectory the stream samples,
    so that the error is the arm's, not the sampling's. Returns (t, err (M, n), rms per joint,
    max |err| per joint); empty without commands.
    """
    n = len(run.joint_names)
    if run.cmd_t.size == 0:
        return np.empty(0), np.empty((0, n)), np.zeros(n), np.zeros(n)
    inside = (run.js_t >= run.cmd_t[0]) & (run.js_t <= run.cmd_t[-1])
    t = run.js_t[inside]
    k = np.clip(np.searchsorted(run.cmd_t, t, side='right') - 1, 0, run.cmd_t.size - 1)
    dt = (t - run.cmd_t[k])[:, None]
    q_cmd = run.cmd_q[k] + run.cmd_qd[k] * dt + 0.5 * run.cmd_qdd[k] * dt ** 2
    err = q_cmd - run.js_q[inside]
    if err.size == 0:
        return t, err, np.zeros(n), np.zeros(n)
    return t, err, np.sqrt(np.mean(err ** 2, axis=0)), np.abs(err).max(axis=0)


def _robot_order(run, robot):
    """Column indices mapping the run's joints to ``robot``'s order, or None if they differ."""
    names = list(robot.joint_names)
    if sorted(names) != sorted(run.joint_names):
        return None
    return [run.joint_names.index(n) for n in names]


def commanded_ee(run, robot):
    """FK of the joint_command setpoints: (N, 3) commanded EE positions, or None when the run's
    joints are not ``robot``'s."""
    order = _robot_order(run, robot)
    if order is None or run.cmd_t.size == 0:
        return None
    return robot.fk_batch(run.cmd_q[:, order])[:, :3, 3]


def ee_tracking(run, robot):
    """End-effector tracking error |FK(q_cmd(t)) - x(t)| at the joint_states times t inside the
    commanded span, x = FK(joint_states) (the pose the kinematics node publishes as ee_pose).

    q_cmd(t) as in :func:`tracking`. Returns (t, err (M,) m, rms m, max m), or None when the
    run's joints are not ``robot``'s.
    """
    order = _robot_order(run, robot)
    if order is None:
        return None
    t, err, _, _ = tracking(run)
    if t.size == 0:
        return t, np.empty(0), 0.0, 0.0
    inside = (run.js_t >= run.cmd_t[0]) & (run.js_t <= run.cmd_t[-1])
    q = run.js_q[inside]
    q_cmd = q + err
    e = np.linalg.norm(robot.fk_batch(q_cmd[:, order])[:, :3, 3]
                       - robot.fk_batch(q[:, order])[:, :3, 3], axis=1)
    return t, e, float(np.sqrt(np.mean(e ** 2))), float(e.max())


def plot_run(run, out_png, title=None, robot=None):
    """Write the figure of a :data:`Run` to ``out_png``; returns the path.

    With ``robot`` (kinematics.Robot with the run's joints) the end-effector panel also shows the
    commanded path, FK of joint_command, next to the actual one (ee_pose, else FK of
    joint_states), and the EE tracking error in its title.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = len(run.joint_names)
    fig = plt.figure(figsize=(3.2 * n + 4.5, 10), constrained_layout=True)
    gs = fig.add_gridspec(4, n + 1, width_ratios=[1] * n + [1.3])
    js_qdd = (np.gradient(run.js_qd, run.js_t, axis=0) if run.js_t.size > 2
              else np.full_like(run.js_qd, np.nan))
    te, err, _, _ = tracking(run)
    rows = (('q', run.cmd_q, run.js_q, 'rad'), ('qd', run.cmd_qd, run.js_qd, 'rad/s'),
            ('qdd', run.cmd_qdd, js_qdd, 'rad/s$^2$'))
    for j, name in enumerate(run.joint_names):
        for r, (label, c, a, unit) in enumerate(rows):
            ax = fig.add_subplot(gs[r, j])
            if run.cmd_t.size:
                ax.plot(run.cmd_t, c[:, j], lw=1.2, label='commanded')
            ax.plot(run.js_t, a[:, j], lw=1.0, ls='--', label='actual')
            ax.set_ylabel(f'{label} [{unit}]')
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(name)
                if j == 0:
                    ax.legend(fontsize=8)
        ax = fig.add_subplot(gs[3, j])
        if te.size:
            ax.plot(te, err[:, j] * 1e3, lw=1.0, color='C3')
        ax.set_ylabel('q_cmd - q [mrad]')
        ax.set_xlabel('t [s]')
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(gs[:, n])
    cmd_ee = None if robot is None else commanded_ee(run, robot)
    actual, source = run.ee_xyz, 'ee_pose'
    if not actual.size and robot is not None and _robot_order(run, robot) is not None \
            and run.js_t.size:
        actual = robot.fk_batch(run.js_q[:, _robot_order(run, robot)])[:, :3, 3]
        source = 'FK of joint_states'
    if cmd_ee is not None:
        ax.plot(cmd_ee[:, 0], cmd_ee[:, 1], lw=2.2, color='C0', alpha=0.6,
                label='commanded (FK of joint_command)')
    if actual.size:
        ax.plot(actual[:, 0], actual[:, 1], lw=1.0, ls='--', color='C1',
                label=f'actual ({source})')
        ax.plot(*actual[0, :2], 'o', color='C2', label='start')
        ax.plot(*actual[-1, :2], 's', color='C3', label='end')
    if cmd_ee is not None or actual.size:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, 'no ee_pose in this bag', ha='center', transform=ax.transAxes)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    head = 'end-effector path x/y'
    trk = None if robot is None else ee_tracking(run, robot)
    if trk is not None and trk[1].size:
        head += f'\nEE error rms {1e3 * trk[2]:.3f} mm, max {1e3 * trk[3]:.3f} mm'
    ax.set_title(head)
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def add_arguments(parser):
    """Declare the options of ``plot``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory or .mcap file')
    parser.add_argument('-o', '--output', metavar='PNG',
                        help='output image (default: next to the bag, <bag>.png)')
    parser.add_argument('--robot', default='lab_3dof',
                        help='robot (builtin name or file) for the commanded end-effector path '
                             '(FK of joint_command); "none" to skip (default lab_3dof)')


def run(args):
    """Plot the bag; exit code 2 when it cannot be read or has nothing to plot."""
    from pathlib import Path

    from ..bag import BagError

    out = args.output
    if out is None:                        # next to the bag: run/bag -> run/bag.png
        p = Path(args.bag)
        out = str(p.with_name(p.name + '.png')) if p.is_dir() else str(p.with_suffix('.png'))
    try:
        robot = None
        if getattr(args, 'robot', 'none') not in (None, '', 'none'):
            from ..kinematics import load_robot
            robot = load_robot(args.robot)
        data = load_run(args.bag)
        plot_run(data, out, title=str(args.bag), robot=robot)
    except (BagError, OSError, ValueError, RuntimeError) as exc:
        print(f'trajectory-planner plot: error: {exc}', file=sys.stderr)
        return 2
    print(out)
    return 0
