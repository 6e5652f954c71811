"""The ``trajectory-planner`` command.

Each subcommand lives in ``trajectory_planner/commands/<name>.py`` with ``add_arguments(parser)``
and ``run(args) -> int``. Command modules import rclpy inside ``run`` only, so that the offline
commands (``plan``, ``fk``, ``info``, ``plot``) work without ROS (``view`` imports it, and
foxglove-sdk, only when it runs). A command module that fails to
import is a bug and fails loudly.
"""

import argparse
import importlib
import os
import sys

from .errors import BagError, KinematicsError, PlanningError

COMMANDS = {
    'plan': 'Plan a trajectory offline from a YAML/JSON spec (no ROS needed).',
    'fk': 'Forward kinematics, Jacobian and singularity measures of a robot at q.',
    'demo': 'Run the whole graph (planner, sim_arm, kinematics, recorder) on the lab motions.',
    'send': 'Send a goal, or execute a plan spec, on the running graph and summarise it.',
    'info': 'Summarise an MCAP bag: topics, types, counts, rates, duration, loss.',
    'plot': 'Plot a bag: q, qd, qdd per joint, commanded vs actual, tracking error, EE path.',
    'replay': 'Publish a bag\'s messages with their recorded timing.',
    'view': 'Serve the running graph to Foxglove over its WebSocket protocol (127.0.0.1).',
}


def build_parser(names=None):
    """The argument parser; ``names`` restricts it to those subcommands."""
    parser = argparse.ArgumentParser(
        prog='trajectory-planner',
        description='Smooth, limit-respecting joint trajectories for ROS 2.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    for name, help_text in COMMANDS.items():
        if names is not None and name not in names:
            continue
        mod = importlib.import_module(f'trajectory_planner.commands.{name}')
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None):
    """Entry point: parse, dispatch, and turn library errors into one line on stderr."""
    argv = sys.argv[1:] if argv is None else list(argv)
    wanted = [a for a in argv if a in COMMANDS][:1] or None
    args = build_parser(wanted).parse_args(argv)
    try:
        code = int(args._run(args) or 0)
        sys.stdout.flush()
        return code
    except (PlanningError, KinematicsError, BagError) as exc:
        print(f'trajectory-planner {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:         # `... | head`: the reader has what it wanted
        _drop_stdout()
        return 141
    except OSError as exc:          # a full disk or a failing device behind stdout or a file
        _drop_stdout()
        where = f'{exc.filename}' if exc.filename else 'writing the output'
        print(f'trajectory-planner {args.command}: error: {where}: {exc.strerror or exc}',
              file=sys.stderr)
        return 2


def _drop_stdout():
    """Point stdout at /dev/null so that the interpreter's final flush has nothing to fail on."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == '__main__':
    sys.exit(main())
