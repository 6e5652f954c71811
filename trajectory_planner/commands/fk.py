"""``trajectory-planner fk --robot NAME|FILE --q Q1,Q2,...``: FK, Jacobian and singularity at q.

No ROS needed. ``--robot`` is a builtin name (``lab_3dof``, ``puma560``, ``ur5e``) or a robot
file (robot YAML or URDF; ``--base``/``--tip`` pick the chain in a URDF file). ``--q`` takes
comma-separated joint values in rad (or m), each a number or an expression over ``pi`` as in
specs (``-pi/2``, ``-2*pi/3``, ``0.5pi``); negative first values work without ``=``
(``--q -1,0,0``). Output: a readable summary, or with ``--format json`` one object with
``pose`` (4x4), ``position``, ``quaternion`` (x, y, z, w), ``jacobian`` (6 x n, rows vx vy vz
wx wy wz, base frame), ``manipulability``, ``condition_number``, ``sigma_min``,
``lost_direction``, ``singular`` and, for planar arms, ``task`` (x, y, phi) and
``task_jacobian``.
"""

import json
import math
import re
import sys

from ..errors import KinematicsError, SpecError
from ..kinematics import load_robot, load_urdf, quaternion_from_matrix
from ..limits import number


def parse_q(text):
    """Parse ``'0,-pi/2,0.3'`` into floats (see :func:`~trajectory_planner.limits.number`).

    Raises KinematicsError naming the value (1-based) that is not a finite number.
    """
    out = []
    for i, p in enumerate(text.split(',')):
        try:
            out.append(number(p, '--q'))
        except SpecError:
            raise KinematicsError(f'--q: value {i + 1} ({p.strip()!r}) is not a finite number '
                                  f'(or an expression over pi such as -pi/2)') from None
    return out


def add_arguments(parser):
    """Declare the options of ``fk``."""
    # let '--q -1,0,0' through: values that start with '-' and a digit or '.' are not options
    parser._negative_number_matcher = re.compile(r'^-(\d|\.\d|pi)')
    parser.add_argument('--robot', required=True, metavar='NAME|FILE',
                        help='builtin robot name or robot file (YAML or URDF)')
    parser.add_argument('--q', required=True, metavar='Q1,Q2,...',
                        help='joint values, comma separated (rad or m; pi/2 forms allowed)')
    parser.add_argument('--format', choices=('text', 'json'), default='text',
                        help='output format (default text)')
    parser.add_argument('--base', metavar='LINK', help='URDF files: base link of the chain '
                        '(default: the root of the tree)')
    parser.add_argument('--tip', metavar='LINK', help='URDF files: tip link of the chain '
                        '(default: the only leaf)')


def _fmt(v):
    return f'{v: .6f}'


def result_dict(robot, q):
    """The ``fk`` result for ``robot`` at ``q`` as a JSON-ready dict."""
    T, J = robot.fk_jacobian(q)
    T, J = T + 0.0, J + 0.0  # no -0.0 in the output
    s = robot.singularity(q)
    out = {
        'robot': robot.name,
        'joint_names': list(robot.joint_names),
        'q': list(map(float, q)),
        'pose': T.tolist(),
        'position': T[:3, 3].tolist(),
        'quaternion': quaternion_from_matrix(T).tolist(),
        'jacobian': J.tolist(),
        'manipulability': s.manipulability,
        'condition_number': s.condition if math.isfinite(s.condition) else None,
        'sigma_min': s.sigma_min,
        'lost_direction': s.lost_direction.tolist(),
        'singularity_rows': [['vx', 'vy', 'vz', 'wx', 'wy', 'wz'][r] for r in s.rows],
        'singular': s.singular,
    }
    if robot.planar:
        out['task'] = robot.task_pose(q).tolist()
        out['task_jacobian'] = robot.task_jacobian(q).tolist()
    return out


def _text(d):
    lines = [f"robot {d['robot']}  q = [{', '.join(f'{v:.6g}' for v in d['q'])}]"
             f"  ({', '.join(d['joint_names'])})", 'pose (tool in base):']
    lines += ['  ' + ' '.join(_fmt(v) for v in row) for row in d['pose']]
    lines.append('position    ' + ' '.join(_fmt(v) for v in d['position']) + '  m')
    lines.append('quaternion  ' + ' '.join(_fmt(v) for v in d['quaternion']) + '  (x y z w)')
    if 'task' in d:
        x, y, phi = d['task']
        lines.append(f'task        x {x:.6f} m  y {y:.6f} m  phi {phi:.6f} rad')
    lines.append('jacobian (rows vx vy vz wx wy wz, base frame):')
    for name, row in zip(('vx', 'vy', 'vz', 'wx', 'wy', 'wz'), d['jacobian']):
        lines.append(f'  {name} ' + ' '.join(_fmt(v) for v in row))
    cond = d['condition_number']
    rows = ','.join(d['singularity_rows'])
    lines.append(f"manipulability {d['manipulability']:.6g}  condition "
                 f"{'inf' if cond is None else f'{cond:.6g}'}  sigma_min {d['sigma_min']:.6g}"
                 f'  (rows {rows})')
    lost = ' '.join(f'{v:.4f}' for v in d['lost_direction'])
    lines.append(f"singular {'yes' if d['singular'] else 'no'}  (weakest direction {lost})")
    return '\n'.join(lines) + '\n'


def run(args):
    """Load the robot, evaluate at q and print; returns the exit code."""
    if args.base or args.tip:
        if not args.robot.endswith(('.urdf', '.xml')):
            raise KinematicsError('--base/--tip apply to URDF files only (robot YAML files '
                                  'name base_link/tip_link themselves)')
        robot = load_urdf(args.robot, args.base, args.tip)
    else:
        robot = load_robot(args.robot)
    q = parse_q(args.q)
    robot.check_q(q)
    d = result_dict(robot, q)
    if args.format == 'json':
        sys.stdout.write(json.dumps(d) + '\n')
    else:
        sys.stdout.write(_text(d))
    return 0
