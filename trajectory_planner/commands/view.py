"""``trajectory-planner view``: serve the running graph to Foxglove (its WebSocket protocol, on
127.0.0.1) until Ctrl-C.

Runs the ``view`` node (:mod:`trajectory_planner.ros.view`) in the current ROS_DOMAIN_ID: the
robot model (``robot_description``), ``/tf``, ``/tf_static``, ``joint_states``,
``planned_trajectory``, ``robot_markers`` and ``ee_pose``, CDR passed through as published. In
Foxglove: Open connection -> Foxglove WebSocket -> ``ws://127.0.0.1:PORT``, then a 3D panel
shows the arm. Needs foxglove-sdk (the ``view`` extra).
"""

import importlib.util
import sys


def add_arguments(parser):
    """Declare the options of ``view``."""
    parser.add_argument('--port', type=int, default=8765,
                        help='TCP port on 127.0.0.1 (default 8765; 0: any free port, printed)')
    parser.add_argument('--topics', default=None,
                        help='comma-separated topics to serve (default: robot_description, '
                             '/tf, /tf_static, joint_states, planned_trajectory, robot_markers, '
                             'ee_pose)')


def ros_args(port, topics=None):
    """The ``--ros-args`` of the view node for ``port`` and ``topics`` (a list or None)."""
    out = ['--ros-args', '-p', f'port:={int(port)}']
    if topics:
        out += ['-p', 'topics:=[' + ','.join(topics) + ']']
    return out


def run(args):
    """Serve until Ctrl-C; 2 when foxglove-sdk is missing or the port cannot be served."""
    if not 0 <= args.port <= 65535:
        print(f'trajectory-planner view: error: --port: expected 0..65535, got {args.port}',
              file=sys.stderr)
        return 2
    if importlib.util.find_spec('foxglove') is None:
        print('trajectory-planner view: error: foxglove-sdk is not installed '
              '(pip install -e ".[view]")', file=sys.stderr)
        return 2
    topics = [t.strip() for t in args.topics.split(',') if t.strip()] if args.topics else None
    from ..ros.view import main
    return main(['trajectory-planner-view'] + ros_args(args.port, topics))
