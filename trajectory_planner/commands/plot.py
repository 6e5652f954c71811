"""``trajectory-planner plot BAG [-o PNG]``: the figures of a recorded run, drawn like the
lecture's (q, qd, qdd over time with the blend times marked).

One PNG (matplotlib, Agg backend, constrained layout, one legend below the plots): for every
joint q, qd and qdd over time, commanded (``joint_command``, or when the run has none the
controller's reference on ``<controller>/controller_state``) against actual (``joint_states``;
the actual qdd is the finite difference of the measured qd), with ``--robot`` its limits as lines
on every derivative (velocity, acceleration, and the commanded jerk -- finite differences of the
commanded qdd -- in a row of its own when the robot has jerk limits), the tracking error
q_cmd - q, and the end-effector path in x/y: commanded (FK of ``joint_command``, with ``--robot``)
and actual (``ee_pose``, else FK of ``joint_states``).

Time is counted from the start of the motion (t = 0: the first plan's start; the title gives its
bag time); every plan's start is a grey line, and each plan's switching times, found in its
recorded samples (:func:`run_data.plan_switches`: the blend times t_b and t_f - t_b of an LSPB
or trapezoid, an S-curve's phase switches, a cubic's via points), are dotted lines, labelled in
the q row. A plan whose commanded end effector runs on a circle (``demo --scenario circle``)
adds the circle's angle theta(t) and its rate, commanded and actual, with its time law's
switching times (:func:`run_data.circle_plans`). No running ROS graph is needed; messages are
decoded by :mod:`trajectory_planner.cdr`.

:func:`load_run`, :func:`tracking`, :func:`measured_peaks` and :func:`stream_warnings`
(:mod:`.run_data`) are also used by ``demo`` and ``send`` for their summaries.
"""

import sys
import textwrap

import numpy as np

from ..switching import blend_labels
from .run_data import (
    CirclePlan,
    Plan,
    Run,
    _robot_order,
    circle_plans,
    commanded_ee,
    commanded_jerk,
    derivative_limits,
    ee_tracking,
    load_run,
    measured_peaks,
    plan_switches,
    stream_warnings,
    tracking,
)

__all__ = ['Run', 'Plan', 'CirclePlan', 'load_run', 'tracking', 'commanded_ee', 'ee_tracking',
           'derivative_limits', 'commanded_jerk', 'plan_switches', 'circle_plans',
           'measured_peaks', 'stream_warnings', 'run_figure', 'plot_run']

# vertical lines: a plan's start, a switching time (below the data: zorder 2)
START_STYLE = {'color': '0.45', 'lw': 0.9, 'ls': '-', 'zorder': 1.4}
SWITCH_STYLE = {'color': 'k', 'lw': 0.8, 'ls': ':', 'zorder': 1.5}
MARKER_Z = 5                     # markers above every line
LABEL_GAP = 0.05                 # fraction of a time axis between two labels of its lines


def plot_run(run, out_png, title=None, robot=None):
    """Write the figure of a :data:`Run` (:func:`run_figure`) to ``out_png``; returns the path."""
    import matplotlib.pyplot as plt
    fig = run_figure(run, title, robot)
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def _time_span(run):
    """(lo, hi) s of the time axes: from the first plan's start to the end of the last plan
    (without plans: the commanded samples, else joint_states), with a 3 % margin."""
    if run.plans:
        lo, hi = run.plans[0].start, max(float(p.t[-1]) for p in run.plans)
    elif run.cmd_t.size:
        lo, hi = float(run.cmd_t[0]), float(run.cmd_t[-1])
    elif run.js_t.size:
        lo, hi = float(run.js_t[0]), float(run.js_t[-1])
    else:
        lo, hi = 0.0, 1.0
    pad = 0.03 * (hi - lo) if hi > lo else 0.5
    return lo - pad, hi + pad


def _mark(ax, x, style, gid, text=None):
    """A vertical line at x (s) in ``style``, gid ``gid``; with ``text`` a label beside its top."""
    line = ax.axvline(x, **style)
    line.set_gid(gid)
    if text:
        ax.text(x, 0.98, text, transform=ax.get_xaxis_transform(), rotation=90, ha='right',
                va='top', fontsize=7, color=style['color'], zorder=MARKER_Z,
                bbox={'fc': 'white', 'ec': 'none', 'alpha': 0.7, 'pad': 0.5})
    return line


def _switch_marks(run, switches, span):
    """Per joint, [(x s, label or None)] of every plan's switching times (labels:
    :func:`blend_labels`, with the time from the plan's start; None for a switch within
    ``LABEL_GAP`` of the axis from the last labelled one, whose label would overlap)."""
    n = len(run.joint_names)
    out = [[] for _ in range(n)]
    last = [-np.inf] * n
    for p, per_joint in zip(run.plans, switches):
        for j, r in enumerate(per_joint):
            if r is None or not r.times.size:
                continue
            for x, lab in zip(r.times, blend_labels(r.times, p.start, p.t[-1], r.flat)):
                free = x - last[j] >= LABEL_GAP * (span[1] - span[0])
                out[j].append((float(x), f'{lab} = {x - p.start:.3f} s' if free else None))
                last[j] = x if free else last[j]
    return out


def _labelled(xs, span):
    """Which of the increasing times ``xs`` get a label: each ``LABEL_GAP`` of the axis from
    the last labelled one."""
    keep, last = [], -np.inf
    for x in xs:
        keep.append(x - last >= LABEL_GAP * (span[1] - span[0]))
        last = x if keep[-1] else last
    return keep


def _wrap(text, width_in, fontsize):
    """``text`` wrapped to lines that fit ``width_in`` inches at ``fontsize`` points."""
    width = max(20, int(width_in * 72 / (0.62 * fontsize)))
    return '\n'.join(textwrap.fill(line, width) for line in str(text).splitlines())


def run_figure(run, title=None, robot=None):
    """The matplotlib figure of a :data:`Run` (Agg backend): one column per joint, rows q, qd,
    qdd (, jerk), tracking error over the time from the motion's start, with the plans' starts
    and switching times (:func:`plan_switches`) as vertical lines; the end-effector path on the
    right, and below it a circle plan's theta(t) and rate (:func:`circle_plans`).

    With ``robot`` (kinematics.Robot with the run's joints) every derivative plot has the robot's
    limits as lines (:func:`derivative_limits`), a jerk row is added when the robot has jerk
    limits (:func:`commanded_jerk`), and the end-effector panel also shows the commanded path,
    FK of joint_command, next to the actual one (ee_pose, else FK of joint_states), and the EE
    tracking error in its title.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    n = len(run.joint_names)
    limits = derivative_limits(run, robot)
    js_qdd = (np.gradient(run.js_qd, run.js_t, axis=0) if run.js_t.size > 2
              else np.full_like(run.js_qd, np.nan))
    te, err, _, _ = tracking(run)
    rows = [('q', run.cmd_q, run.js_q, 'rad', None), ('qd', run.cmd_qd, run.js_qd, 'rad/s', 1),
            ('qdd', run.cmd_qdd, js_qdd, 'rad/s$^2$', 2)]
    cmd_t = run.cmd_t
    if 3 in limits:                      # jerk where there are jerk limits: the commanded one
        cmd_t, jerk = commanded_jerk(run)
        rows.append(('jerk', jerk, None, 'rad/s$^3$', 3))
    k = len(rows)
    span = _time_span(run)
    marks = _switch_marks(run, plan_switches(run), span)
    circles = circle_plans(run, robot)
    xlabel = ('t [s] from the start of plan 1' if run.plans else 't [s] from the first command')
    width = 3.2 * n + 4.5
    fig = plt.figure(figsize=(width, 2.5 * (k + 1) + 0.6), layout='constrained')
    gs = fig.add_gridspec(k + 1, n + 1, width_ratios=[1] * n + [1.3])
    named = _labelled([p.start for p in run.plans], span) if len(run.plans) > 1 else []
    time_axes = []
    for j, name in enumerate(run.joint_names):
        for r, (label, c, a, unit, order) in enumerate(rows + [('error', None, None, '', None)]):
            ax = fig.add_subplot(gs[r, j], sharex=time_axes[0] if time_axes else None)
            time_axes.append(ax)
            for i, p in enumerate(run.plans):
                _mark(ax, p.start, START_STYLE, 'plan_start',
                      f'plan {i + 1}' if r == 0 and named and named[i] else None)
            for x, text in marks[j]:
                _mark(ax, x, SWITCH_STYLE, 'switch', text if r == 0 else None)
            if label == 'error':
                if te.size:
                    ax.plot(te, err[:, j] * 1e3, lw=1.0, color='C3')
                ax.set_ylabel('q_cmd - q [mrad]')
                ax.set_xlabel(xlabel)
            else:
                t = cmd_t if label == 'jerk' else run.cmd_t
                if t.size:
                    ax.plot(t, c[:, j], lw=1.2, color='C0', zorder=2.2)
                if a is not None:
                    ax.plot(run.js_t, a[:, j], lw=1.0, ls='--', color='C1', zorder=2.1)
                if order in limits and np.isfinite(limits[order][j]):
                    for sign in (1, -1):
                        ax.axhline(sign * limits[order][j], color='C3', lw=0.8, ls=':')
                ax.set_ylabel(f'{label} [{unit}]')
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(name)
    for ax in time_axes:
        ax.set_xlim(*span)
    ee_rows = slice(0, k - 1) if circles else slice(None)
    ax = fig.add_subplot(gs[ee_rows, n])
    cmd_ee = None if robot is None else commanded_ee(run, robot)
    actual, source = run.ee_xyz, 'ee_pose'
    if not actual.size and robot is not None and _robot_order(run, robot) is not None \
            and run.js_t.size:
        actual = robot.fk_batch(run.js_q[:, _robot_order(run, robot)])[:, :3, 3]
        source = 'FK of joint_states'
    if cmd_ee is not None:
        ax.plot(cmd_ee[:, 0], cmd_ee[:, 1], lw=2.2, color='C0', alpha=0.6, zorder=2)
    if actual.size:
        ax.plot(actual[:, 0], actual[:, 1], lw=1.0, ls='--', color='C1', zorder=2.1)
        ax.plot(*actual[0, :2], 'o', color='C2', zorder=MARKER_Z)
        # hollow and larger: a closed path's start shows through its end
        ax.plot(*actual[-1, :2], 's', color='C3', mfc='none', ms=10, mew=1.5, zorder=MARKER_Z)
    for cp in circles:
        ax.plot(*cp.center[:2], '+', color='k', ms=9, zorder=MARKER_Z)
    if cmd_ee is None and not actual.size:
        ax.text(0.5, 0.5, 'no ee_pose in this bag', ha='center', transform=ax.transAxes)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    head = 'end-effector path x/y'
    trk = None if robot is None else ee_tracking(run, robot)
    if trk is not None and trk[1].size:
        head += f'\nEE error rms {1e3 * trk[2]:.3f} mm, max {1e3 * trk[3]:.3f} mm'
    ax.set_title(_wrap(head, width * 1.3 / (n + 1.3), 10), fontsize=10)
    ax.grid(alpha=0.3)
    if circles:
        _circle_axes(fig, gs, k, n, circles, run, span, xlabel)
    handles = [Line2D([], [], color='C0', lw=1.2, label='commanded'),
               Line2D([], [], color='C1', lw=1.0, ls='--', label='actual'),
               Line2D([], [], color='C3', lw=0.8, ls=':', label='limit') if limits else None,
               Line2D([], [], **{**SWITCH_STYLE, 'lw': 1.2}, label='switching time')
               if any(marks) or any(cp.switches.size for cp in circles) else None,
               Line2D([], [], **START_STYLE, label='plan start') if run.plans else None,
               Line2D([], [], color='C0', lw=2.2, alpha=0.6,
                      label='EE commanded (FK of the command)') if cmd_ee is not None else None,
               Line2D([], [], color='C1', lw=1.0, ls='--', label=f'EE actual ({source})')
               if actual.size else None,
               Line2D([], [], color='C2', marker='o', ls='none', label='EE start')
               if actual.size else None,
               Line2D([], [], color='C3', marker='s', mfc='none', ms=10, mew=1.5, ls='none',
                      label='EE end')
               if actual.size else None,
               Line2D([], [], color='k', marker='+', ms=9, ls='none', label='circle centre')
               if circles else None]
    handles = [h for h in handles if h is not None]
    fig.legend(handles=handles, loc='outside lower center', ncols=min(len(handles), 5),
               fontsize=8, frameon=False)
    origin = f't = 0: bag time {run.t0:.3f} s'
    fig.suptitle(_wrap(f'{title}\n{origin}' if title else origin, width, 12), fontsize=12)
    return fig


def _circle_axes(fig, gs, k, n, circles, run, span, xlabel):
    """theta(t) and its rate of the circle plans in the right column's last two rows."""
    ax_t = fig.add_subplot(gs[k - 1, n])
    ax_r = fig.add_subplot(gs[k, n], sharex=ax_t)
    for cp in circles:
        p = run.plans[cp.index]
        for ax, c, a in ((ax_t, cp.theta, cp.js_theta), (ax_r, cp.theta_dot, cp.js_theta_dot)):
            _mark(ax, p.start, START_STYLE, 'plan_start')
            ax.plot(cp.t, c, lw=1.2, color='C0', zorder=2.2)
            if a.size:
                ax.plot(cp.js_t, a, lw=1.0, ls='--', color='C1', zorder=2.1)
        # theta's rate is piecewise linear between its switches: theta's acceleration constant
        labels = blend_labels(cp.switches, p.start, p.t[-1], True)
        for x, lab, free in zip(cp.switches, labels, _labelled(cp.switches, span)):
            _mark(ax_t, x, SWITCH_STYLE, 'switch', f'{lab} = {x - p.start:.3f} s' if free else None)
            _mark(ax_r, x, SWITCH_STYLE, 'switch')
    cp = circles[0]
    ax_t.set_title(f'circle: r = {1e3 * cp.radius:.1f} mm, '
                   f'{cp.theta[-1] / (2 * np.pi):.2f} turns', fontsize=10)
    ax_t.set_ylabel('theta [rad]')
    ax_r.set_ylabel('theta rate [rad/s]')
    ax_r.set_xlabel(xlabel)
    for ax in (ax_t, ax_r):
        ax.set_xlim(*span)
        ax.grid(alpha=0.3)


def add_arguments(parser):
    """Declare the options of ``plot``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory or .mcap file')
    parser.add_argument('-o', '--output', metavar='PNG',
                        help='output image (default: next to the bag, <bag>.png)')
    parser.add_argument('--robot', default='lab_3dof',
                        help='robot (builtin name or file) for the limit lines, the commanded '
                             'end-effector path (FK of joint_command) and a circle plan\'s '
                             'angle; "none" to skip (default lab_3dof)')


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
