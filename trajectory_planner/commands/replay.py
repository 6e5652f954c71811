"""``trajectory-planner replay BAG``: publish a bag's messages with their recorded timing.

Runs the ``replay`` node (see :mod:`trajectory_planner.ros.replay`) in this process, with a
plain-text progress bar on stderr. Needs ROS (rclpy is imported inside ``run``).

It refuses to play into topics that live nodes publish (``--namespace NS`` plays beside them,
``--force`` plays anyway). Options out of range are exit 2 with one line; SIGINT/SIGTERM stop
the replay, which then says how far it got and exits 130/143.
"""

import sys
import time


def add_arguments(parser):
    """Declare the options of ``replay``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, metavar='F',
                        help='playback speed factor (default 1.0)')
    parser.add_argument('--loop', action='store_true', help='start over at the end')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='play only these topics')
    parser.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                        help='publish bag topic FROM on TO (repeatable)')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock (rosgraph_msgs/Clock) with the bag time')
    parser.add_argument('--clock-rate', type=float, default=100.0, metavar='HZ',
                        help='/clock rate (default 100)')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S',
                        help='wait S seconds before playing (discovery)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='wait (at most --wait-timeout s) until each topic has N subscribers')
    parser.add_argument('--wait-timeout', type=float, default=10.0, metavar='S',
                        help='longest wait for subscribers (default 10)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='publish every topic under /NS (beside a running graph)')
    parser.add_argument('--live-check', type=float, default=1.5, metavar='S',
                        help='look S seconds for live publishers on the topics first (0: do '
                             'not look; default 1.5)')
    parser.add_argument('--force', action='store_true',
                        help='play even when live nodes publish on the topics')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')

# numeric options, checked against the range of the node parameter of the same name
_NUMERIC = ('rate', 'start_offset', 'clock_rate', 'delay', 'wait_for_subscribers',
            'wait_timeout', 'live_check')


class ProgressBar:
    """A one-line text progress bar on a stream, redrawn at most ``max_hz`` times a second."""

    def __init__(self, stream=sys.stderr, width=30, max_hz=10.0):
        self.stream = stream
        self.width = width
        self.min_dt = 1.0 / max_hz
        self._last = 0.0

    def __call__(self, done, total, elapsed, duration, force=False):
        """Draw the bar for ``done`` of ``total`` messages, ``elapsed`` of ``duration`` s."""
        now = time.monotonic()
        if not force and now - self._last < self.min_dt and done < total:
            return
        self._last = now
        frac = min(done / total, 1.0) if total else 1.0
        filled = int(round(frac * self.width))
        bar = '#' * filled + '-' * (self.width - filled)
        self.stream.write(f'\r[{bar}] {100 * frac:5.1f}%  {elapsed:7.2f}/{duration:.2f} s  '
                          f'{done}/{total} msgs')
        self.stream.flush()

    def close(self):
        """End the bar's line."""
        self.stream.write('\n')
        self.stream.flush()


def run(args):
    """Play the bag; exit code 0 when done, 2 on a bad bag or option."""
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from ..bag import BagError
    from ..errors import PlanningError
    from ..ros.params import as_number
    from ..ros.replay import PARAMETERS, Replay, parse_remaps
    from ..ros.runtime import BackgroundSpin

    specs = {p.name: p for p in PARAMETERS}
    try:
        for name in _NUMERIC:
            as_number(name, getattr(args, name), *specs[name].range)
        parse_remaps(args.remap)
    except PlanningError as exc:
        option, _, reason = str(exc).partition(': ')
        print(f'trajectory-planner replay: error: --{option.replace("_", "-")}: {reason}',
              file=sys.stderr)
        return 2
    except BagError as exc:
        print(f'trajectory-planner replay: error: {exc}', file=sys.stderr)
        return 2
    overrides = [
        Parameter('bag', value=str(args.bag)),
        Parameter('rate', value=float(args.rate)),
        Parameter('loop', value=bool(args.loop)),
        Parameter('start_offset', value=float(args.start_offset)),
        Parameter('topics', value=list(args.topics) or ['']),
        Parameter('remap', value=list(args.remap) or ['']),
        Parameter('clock', value=bool(args.clock)),
        Parameter('clock_rate', value=float(args.clock_rate)),
        Parameter('delay', value=float(args.delay)),
        Parameter('wait_for_subscribers', value=int(args.wait_for_subscribers)),
        Parameter('wait_timeout', value=float(args.wait_timeout)),
        Parameter('namespace', value=str(args.namespace)),
        Parameter('force', value=bool(args.force)),
        Parameter('live_check', value=float(args.live_check)),
    ]
    # no CLI arguments reach rcl: `--remap a:=b` is this command's option, not a ROS remap
    rclpy.init(args=['trajectory-planner'], signal_handler_options=SignalHandlerOptions.NO)
    signalled = []

    def on_signal(signum, frame):
        signalled.append(signum)
        rclpy.try_shutdown()                # the playback loop ends at its next wait

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    bar = None
    try:
        node = Replay(parameter_overrides=overrides)
        executor = BackgroundSpin(node)
        bar = None if args.no_progress else ProgressBar()
        node.play(progress=bar)
        if signalled or node.interrupted:
            if bar is not None:
                bar.close()
                bar = None
            sig = signalled[0] if signalled else signal.SIGINT
            print(f'trajectory-planner replay: interrupted by {signal.Signals(sig).name} after '
                  f'{sum(node.published.values())} of {node.total} messages', file=sys.stderr)
            return 128 + sig
        return 0
    except BagError as exc:
        print(f'trajectory-planner replay: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            executor.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
