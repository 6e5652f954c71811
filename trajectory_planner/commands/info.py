"""``trajectory-planner info BAG``: topics, types, counts, rates, duration and loss of a bag.

No ROS needed. BAG is a rosbag2 directory or an ``.mcap`` file; a file whose writer was killed
is read up to its last complete chunk and reported as truncated.
"""

import json
import sys


def add_arguments(parser):
    """Declare the options of ``info``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory or .mcap file')
    parser.add_argument('--format', choices=('text', 'json'), default='text',
                        help='output format (default text)')
    parser.add_argument('--recover', metavar='OUT',
                        help='also rewrite the bag as a complete bag OUT (directory or .mcap), '
                             'e.g. after the recorder was killed')


def run(args):
    """Print the summary of the bag; exit code 2 when it cannot be read."""
    from ..bag import BagError, bag_info, format_info, recover

    try:
        info = bag_info(args.bag)
    except (BagError, OSError) as exc:
        print(f'trajectory-planner info: error: {exc}', file=sys.stderr)
        return 2
    if args.recover:
        try:
            fixed = recover(args.bag, args.recover)
        except (BagError, OSError) as exc:
            print(f'trajectory-planner info: error: {exc}', file=sys.stderr)
            return 2
        print(f'trajectory-planner info: wrote {fixed["path"]} ({fixed["message_count"]} '
              f'messages)', file=sys.stderr)
    if args.format == 'json':
        sys.stdout.write(json.dumps(info, indent=2) + '\n')
    else:
        sys.stdout.write(format_info(info) + '\n')
    return 0
