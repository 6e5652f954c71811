"""``replay`` node: publish a bag's messages with their recorded timing.

The serialized messages are published unchanged (raw CDR), each topic with the QoS its
publishers offered when it was recorded (``offered_qos_profiles``; rosbag2's rule: that
profile when all recorded offers agree, else the ROS default), so a latched
``planned_trajectory`` is replayed transient local. Parameters: ``bag``, ``rate`` (time
factor), ``loop``, ``start_offset`` [s into the bag], ``topics`` (subset), ``remap``
(``from:=to``), ``clock`` (publish rosgraph_msgs/Clock with the bag time at ``clock_rate``),
``delay`` [s] and ``wait_for_subscribers`` (wait until every publisher has that many matched
subscriptions, at most ``wait_timeout`` s, then ``MATCH_SETTLE`` s more so that the
subscribers have matched the publishers too). The node ends by itself when the bag is done
(unless ``loop``).

Into a running graph: before playing, the node looks for ``live_check`` seconds (discovery) for
other publishers on the topics it would publish. It refuses (BagError) when it finds any, since
replayed goals, commands and joint states would fight the live nodes, unless ``force`` is set
(then it warns). ``namespace`` puts every replayed topic (and ``/clock``) under ``/<namespace>``,
beside the live graph instead of into it. ``interrupted`` tells whether the context went down
before the bag was done.
"""

import sys
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from trajectory_planner.bag import BagError, bag_info, read_messages, read_topics
from trajectory_planner.ros import runtime
from trajectory_planner.ros.params import Param, declare
from trajectory_planner.ros.qos import offer_for_recorded
from trajectory_planner.ros.recorder import import_message, string_list


def parse_remaps(items):
    """``['a:=b', ...]`` -> ``{'a': 'b'}``; raises BagError on a malformed item."""
    out = {}
    for item in items:
        src, sep, dst = item.partition(':=')
        if not sep or not src or not dst:
            raise BagError(f'remap {item!r}: expected FROM:=TO')
        out[src] = dst
    return out


MATCH_SETTLE = 0.25   # s after the publishers see their subscribers (see wait_for_matches)
# all read-only: (name, default, description[, range])
PARAMETERS = tuple(Param(name, default, text, True, *rest) for name, default, text, *rest in (
    ('bag', '', 'Bag to play: rosbag2 directory or .mcap file.'),
    ('rate', 1.0, 'Playback speed factor (2.0 = twice as fast).', (0.001, 1000.0)),
    ('loop', False, 'Start over at the end, until shut down.'),
    ('start_offset', 0.0, 'Skip this many seconds at the start of the bag.', (0.0, 1e9)),
    ('topics', [''], 'Topics to play (empty = all).'),
    ('remap', [''], 'Topic remappings FROM:=TO applied to the bag topics.'),
    ('clock', False, 'Publish /clock (rosgraph_msgs/Clock) with the bag time.'),
    ('clock_rate', 100.0, '/clock publishing rate [Hz].', (1.0, 10000.0)),
    ('delay', 0.0, 'Wait this long [s] after creating the publishers.', (0.0, 3600.0)),
    ('wait_for_subscribers', 0, 'Before playing, wait until each publisher has this many '
     'subscribers.', (0, 1000)),
    ('wait_timeout', 10.0, 'Longest wait for subscribers [s].', (0.0, 3600.0)),
    ('namespace', '', 'Publish every topic under /<namespace> (empty = the recorded names).'),
    ('force', False, 'Play even when live publishers use the topics (else refuse).'),
    ('live_check', 1.5, 'How long to look for live publishers on the topics first [s] '
     '(0 = do not look).', (0.0, 60.0)),
))


_UNNAMED = 'a node not yet named'


def _node_text(info):
    if info.node_name == '_NODE_NAME_UNKNOWN_':
        return _UNNAMED
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


def in_namespace(namespace, topic):
    """``topic`` under ``/namespace`` (unchanged when ``namespace`` is empty)."""
    ns = namespace.strip('/')
    if not ns:
        return topic
    return f'/{ns}/{topic.lstrip("/")}'


class Replay(Node):
    """Publish a bag with recorded timing (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('replay', **kwargs)
        declare(self, PARAMETERS)
        gp = self.get_parameter
        self.bag = gp('bag').value
        if not self.bag:
            raise BagError('replay: parameter bag is empty; give a bag directory or .mcap file')
        self.rate = float(gp('rate').value)
        self.loop = bool(gp('loop').value)
        self.start_offset = float(gp('start_offset').value)
        self.clock_rate = float(gp('clock_rate').value)
        self.delay = float(gp('delay').value)
        self.wait_for_subscribers = int(gp('wait_for_subscribers').value)
        self.wait_timeout = float(gp('wait_timeout').value)
        self.namespace = str(gp('namespace').value)
        self.force = bool(gp('force').value)
        self.live_check = float(gp('live_check').value)
        self.interrupted = False
        self.exit_status = 0
        wanted = string_list(self, 'topics')
        remaps = parse_remaps(string_list(self, 'remap'))
        remaps = {self.resolve_topic_name(k): self.resolve_topic_name(v)
                  for k, v in remaps.items()}

        self.info = bag_info(self.bag)
        available = read_topics(self.bag)
        selected = set(available)
        if wanted:
            resolved = {self.resolve_topic_name(t) for t in wanted}
            unknown = sorted(resolved - set(available))
            if unknown:
                raise BagError(f'topics: {unknown} not in bag {self.bag} '
                               f'(it has {sorted(available)})')
            selected = resolved
        self.bag_publishers = {}
        self.output_names = {}
        for name in sorted(selected):
            tinfo = available[name]
            try:
                msg_type = import_message(tinfo.type_name)
            except (ImportError, AttributeError, BagError) as exc:
                if wanted:
                    raise BagError(f'{name}: type {tinfo.type_name} is not available here '
                                   f'({exc})') from None
                self.get_logger().warning(f'skipping {name}: type {tinfo.type_name} is not '
                                          f'available here ({exc})')
                continue
            out = in_namespace(self.namespace, remaps.get(name, name))
            qos = offer_for_recorded(tinfo.qos_profiles)
            self.bag_publishers[name] = self.create_publisher(msg_type, out, qos)
            self.output_names[name] = out
        selected = set(self.bag_publishers)
        counts = {t['name']: t['count'] for t in self.info['topics']}
        self.total = sum(counts.get(t, 0) for t in selected)
        self.clock_pub = (self.create_publisher(Clock, in_namespace(self.namespace, '/clock'),
                                                QoSProfile(depth=10))
                          if gp('clock').value else None)
        self.published = {name: 0 for name in selected}
        self.done = False
        self._last_clock = 0
        self.get_logger().info(
            f'replaying {self.bag}: {self.total} messages on {len(selected)} topics, '
            f'{self.info["duration_s"]:.3f} s at rate {self.rate}')

    # -- helpers -------------------------------------------------------------------------
    def _publish_clock(self, bag_ns):
        if self.clock_pub is not None:
            bag_ns = max(int(bag_ns), self._last_clock)      # /clock never goes backwards
            self._last_clock = bag_ns
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 10 ** 9)
            self.clock_pub.publish(msg)

    def _wait_until(self, wall_target, bag_at, bag_target=None):
        """Sleep until ``wall_target`` (perf_counter s), publishing /clock meanwhile.

        The clock follows the wall time mapped to the bag (``bag_at``), capped at
        ``bag_target`` (the next message's time).
        """
        period = 1.0 / self.clock_rate
        while self.context.ok():
            now = time.perf_counter()
            remaining = wall_target - now
            if self.clock_pub is not None:
                at = bag_at(now)
                self._publish_clock(at if bag_target is None else min(at, bag_target))
            if remaining <= 0:
                return True
            time.sleep(min(remaining, period if self.clock_pub is not None else 0.05))
        return False

    def wait_for_matches(self):
        """Wait (bounded by ``wait_timeout``) for ``wait_for_subscribers`` on every publisher."""
        if self.wait_for_subscribers <= 0:
            return True
        deadline = time.monotonic() + self.wait_timeout
        while self.context.ok() and time.monotonic() < deadline:
            if all(p.get_subscription_count() >= self.wait_for_subscribers
                   for p in self.bag_publishers.values()):
                # the publisher matches the subscription before the subscription has matched
                # the publisher; until it has, a best-effort reader drops what it is sent
                time.sleep(MATCH_SETTLE)
                return True
            time.sleep(0.02)
        self.get_logger().warning('not every topic has its subscribers; playing anyway')
        return False

    def live_publishers(self):
        """``{topic: [node names]}`` of other nodes publishing on the topics this replay would
        publish, looked for during ``live_check`` seconds (discovery takes a moment)."""
        me = (self.get_name(), self.get_namespace())
        topics = list(self.output_names.values())
        if self.clock_pub is not None:
            topics.append(self.clock_pub.topic_name)
        found = {}
        deadline = time.monotonic() + self.live_check
        while self.context.ok():
            for topic in topics:
                nodes = sorted({_node_text(i) for i in self.get_publishers_info_by_topic(topic)
                                if (i.node_name, i.node_namespace) != me})
                if nodes:
                    found[topic] = nodes
            named = all(_UNNAMED not in nodes for nodes in found.values())
            if (found and named) or time.monotonic() >= deadline:
                return found            # (names arrive a moment after the endpoints)
            time.sleep(0.05)
        return found

    def check_live(self):
        """Refuse (BagError) to play into topics that live nodes publish, unless ``force``."""
        if self.live_check <= 0:
            return
        found = self.live_publishers()
        if not found:
            return
        text = '; '.join(f'{t} by {", ".join(n[:3])}' for t, n in sorted(found.items())[:5])
        if self.force:
            self.get_logger().warning(f'playing into a live graph (force): {text}')
            return
        raise BagError(f'live publishers already use the topics this replay would publish '
                       f'({text}); replayed messages would fight them. Use --namespace NS to '
                       f'publish under /NS, or --force')

    # -- playback ------------------------------------------------------------------------
    def _wait_acked(self):
        from rclpy.duration import Duration
        for topic, pub in self.bag_publishers.items():
            if not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT)):
                self.get_logger().warning(f'{topic}: not every subscriber acknowledged the '
                                          f'replayed messages within {ACK_TIMEOUT:g} s')

    def play(self, progress=None):
        """Play the bag (blocking); ``progress(done, total, bag_elapsed_s, bag_duration_s)``.

        Returns ``{topic: messages published}``. Raises BagError when live publishers use the
        topics (see :meth:`check_live`).
        """
        self.check_live()
        self.wait_for_matches()
        start_ns = self.info['start_ns']
        first_ns = None if start_ns is None else start_ns + int(self.start_offset * 1e9)
        if self.delay > 0:              # /clock holds the replay's first time meanwhile
            self._wait_until(time.perf_counter() + self.delay, lambda _: first_ns or 0)
        if start_ns is None:
            self.done = True
            return dict(self.published)
        duration = max(self.info['duration_s'] - self.start_offset, 0.0)
        selected = set(self.bag_publishers)
        while self.context.ok():
            wall0 = time.perf_counter()
            self._last_clock = 0

            def bag_at(now, wall0=wall0):
                return first_ns + int((now - wall0) * self.rate * 1e9)

            done = 0
            for msg in read_messages(self.bag, selected):
                if msg.log_time < first_ns:
                    continue
                target = wall0 + (msg.log_time - first_ns) / 1e9 / self.rate
                if not self._wait_until(target, bag_at, msg.log_time):
                    break
                self._publish_clock(msg.log_time)
                self.bag_publishers[msg.topic].publish(bytes(msg.data))
                self.published[msg.topic] += 1
                done += 1
                if progress is not None:
                    progress(done, self.total, (msg.log_time - first_ns) / 1e9, duration)
            if not self.loop:
                break
        sent = sum(self.published.values())
        if self.context.ok():
            self._wait_acked()
        self.done = True
        if not self.context.ok():
            self.interrupted = True             # the caller says so: the logger is down
            self.exit_status = 130
        else:
            self.get_logger().info(f'replay finished: {sent} messages')
        return dict(self.published)


#: Seconds the replay waits at its end for reliable subscribers to acknowledge what it sent
#: (Fast DDS acknowledges at its writer's heartbeat, up to 3 s later), so that exiting does not
#: take the last messages along.
ACK_TIMEOUT = 5.0


def main(args=None):
    """Play the bag given by the ``bag`` parameter, then exit."""
    return runtime.run_node(Replay, 'replay', args, executor=SingleThreadedExecutor,
                            work=Replay.play, errors=(BagError,), freeze_gc=False)

if __name__ == '__main__':
    sys.exit(main())
