"""The ``trajectory-planner`` command."""
import sys


def main(argv=None):
    """Entry point."""
    print('trajectory-planner: nothing yet', file=sys.stderr)
    return 0
