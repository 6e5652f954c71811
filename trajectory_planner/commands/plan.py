"""``trajectory-planner plan SPEC``: plan offline from a YAML/JSON spec and print the samples.

No ROS needed. SPEC is a file path or ``-`` for stdin (see :mod:`trajectory_planner.spec`).
Output goes to stdout (or ``--output FILE``) as JSON shaped like trajectory_msgs/JointTrajectory
or as CSV; warnings go to stderr. Bad specs raise SpecError, which the dispatcher prints as one
line and turns into exit code 2.
"""

import json
import sys

EPILOG = """\
profiles: cubic, quintic, sinusoidal, lspb, trapezoidal, spline, polynomial, scurve (joint space;
2 waypoints = point-to-point, more = via points) and the task-space profiles (line, circle, ...).
Omit every waypoint time to have the limits choose the shortest times. limits.jerk is checked
for every profile; scurve keeps it (and a robot's jerk limits).

example:
  trajectory-planner plan config/task_b.yaml --at 0,1.25,2.5,5
  trajectory-planner plan config/limits_goal.yaml --rate 50 --format csv
  trajectory-planner plan config/scurve_goal.yaml --at 0,0.5,1   (jerk-limited)
  trajectory-planner plan config/task_b.yaml --at -1,0,2.5   (negative times work as is)
"""


def add_arguments(parser):
    """Declare the options of ``plan``."""
    import argparse
    import re
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    # let '--at -1,2' through (as fk does for --q): '-' then a digit, '.digit' or pi is a value
    parser._negative_number_matcher = re.compile(r'^-(\d|\.\d|pi)')
    parser.epilog = EPILOG
    parser.add_argument('spec', metavar='SPEC',
                        help="plan spec: a YAML or JSON file, or '-' for stdin")
    when = parser.add_mutually_exclusive_group()
    when.add_argument('--at', metavar='T1,T2,...',
                      help='evaluate exactly at these times (s, on the spec clock)')
    when.add_argument('--rate', type=float, default=None, metavar='HZ',
                      help='sample uniformly at HZ, both ends included (default 100)')
    parser.add_argument('--format', choices=('json', 'csv'), default='json',
                        help='output format (default json)')
    parser.add_argument('--allow-violations', action='store_true',
                        help='warn instead of failing when the trajectory exceeds the limits '
                             '(only possible when waypoint times are given)')
    parser.add_argument('-o', '--output', metavar='FILE',
                        help='write the output to FILE instead of stdout')


def run(args):
    """Load, validate and plan the spec, then write the samples; returns the exit code."""
    from ..errors import SpecError
    from ..spec import parse_times, plan_spec, result_to_csv, result_to_dict, sample_times

    at = parse_times(args.at) if args.at is not None else None
    result = plan_spec(args.spec, allow_violations=args.allow_violations)
    rate = 100.0 if args.rate is None else args.rate
    t = sample_times(result.trajectory, at=at, rate=rate)
    for w in result.warnings:
        print(f'trajectory-planner plan: warning: {w}', file=sys.stderr)
    if args.format == 'csv':
        text = result_to_csv(result, t)
    else:
        text = json.dumps(result_to_dict(result, t)) + '\n'
    if args.output:
        try:
            with open(args.output, 'w', encoding='utf-8') as fh:
                fh.write(text)
        except OSError as exc:
            raise SpecError('--output', f'cannot write {args.output}: {exc.strerror}') from None
    else:
        sys.stdout.write(text)
    return 0
