"""``view`` node: the running graph live in Foxglove, over the Foxglove WebSocket protocol
(``foxglove.websocket.v1``, served by foxglove-sdk on ``127.0.0.1:port``).

Each of ``topics`` is a channel with message encoding ``cdr`` and the ``ros2msg`` schema the
recorder writes into bags (:func:`trajectory_planner.bag_format.message_definition`), and is
subscribed raw as soon as a publisher for it shows up (polled every ``discovery_period`` s,
with a QoS that matches every publisher's offer, as the recorder does); the CDR bytes go to
the subscribed clients exactly as received, log time = receive time. The graph's own topics
(:data:`KNOWN_TYPES`) get their channels at start, before any client connects: foxglove-sdk
(0.30) advertises a channel created while a client is connected before it can take
subscriptions to it, so a client that subscribes at once may be refused ("Unknown channel
ID"; reconnecting helps). Other topics, and a known topic published with another type, get
their channel when discovered. Latched topics
(every publisher transient local: ``robot_description``, ``/tf_static``, a latched
``planned_trajectory``) keep their last message, and a client that subscribes later gets it
too, so Foxglove's 3D panel shows the arm (URDF from ``robot_description``, frames from ``/tf``
and ``/tf_static``) whenever it connects. ``trajectory-planner view`` runs this node; ``demo
--live`` starts it beside the demo graph.
"""

import sys
import threading

import foxglove
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ..bag import BagError
from ..bag_format import message_definition
from . import runtime
from .params import Param, declare, value
from .qos import profile_to_dict, request_for_offers
from .recorder import import_message, string_list

HOST = '127.0.0.1'
DEFAULT_TOPICS = ['robot_description', '/tf', '/tf_static', 'joint_states', 'planned_trajectory',
                  'robot_markers', 'ee_pose']
#: message types of the graph's topics (relative names resolve in the node namespace)
KNOWN_TYPES = {
    'robot_description': 'std_msgs/msg/String',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    'joint_states': 'sensor_msgs/msg/JointState',
    'planned_trajectory': 'trajectory_msgs/msg/JointTrajectory',
    'robot_markers': 'visualization_msgs/msg/MarkerArray',
    'ee_pose': 'geometry_msgs/msg/PoseStamped',
    'joint_command': 'trajectory_msgs/msg/JointTrajectory',
    'jacobian': 'std_msgs/msg/Float64MultiArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
PARAMETERS = (
    Param('port', 8765, 'TCP port of the WebSocket server on 127.0.0.1 (0: any free port)',
          read_only=True, range=(0, 65535)),
    Param('topics', DEFAULT_TOPICS, 'Topics to serve (relative names resolve in the node '
          'namespace).', read_only=True),
    Param('discovery_period', 0.25, 'How often to look for new topics in the graph [s].',
          read_only=True, range=(0.01, 10.0)),
    Param('queue_depth', 100, 'Subscription history depth per topic.', read_only=True,
          range=(1, 100000)),
)


class _Listener:
    """foxglove-sdk ServerListener: notes which channels a client subscribed (server thread)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.subscribed = set()         # channel ids with a new subscription since last look

    def on_subscribe(self, client, channel):
        """A client subscribed ``channel``: its latched message is due again."""
        with self.lock:
            self.subscribed.add(channel.id)

    def take(self):
        """The channel ids subscribed since the last call."""
        with self.lock:
            out, self.subscribed = self.subscribed, set()
        return out


class _Topic:
    __slots__ = ('name', 'type_name', 'channel', 'latched', 'last', 'count', 'sub')

    def __init__(self, name, type_name, channel):
        self.name = name
        self.type_name = type_name
        self.channel = channel
        self.latched = False
        self.last = None            # (bytes, log time ns) of a latched topic
        self.count = 0
        self.sub = None


class ViewNode(Node):
    """Serve the configured topics to Foxglove (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('view', **kwargs)
        self.params = declare(self, PARAMETERS)
        port = value(self, self.params['port'])
        self.wanted = {self.resolve_topic_name(t) for t in string_list(self, 'topics')}
        self.queue_depth = value(self, self.params['queue_depth'])
        self.context_fg = foxglove.Context()
        self.listener = _Listener()
        try:
            self.server = foxglove.start_server(name='trajectory_planner', host=HOST, port=port,
                                                context=self.context_fg,
                                                server_listener=self.listener)
        except Exception as exc:    # noqa: BLE001 - the SDK raises its own error types
            raise OSError(f'cannot serve on {HOST}:{port}: {exc}') from None
        self.port = self.server.port
        self.url = f'ws://{HOST}:{self.port}'
        self.topics = {}            # name -> _Topic (None: cannot be served)
        self.by_channel = {}
        known = {self.resolve_topic_name(k): v for k, v in KNOWN_TYPES.items()}
        for name in sorted(self.wanted & set(known)):
            self._add_channel(name, known[name])
        self._me = (self.get_name(), self.get_namespace())
        self.create_timer(value(self, self.params['discovery_period']), self._discover)
        self.get_logger().info(f'serving {sorted(self.wanted)} on {self.url} (Foxglove: Open '
                               f'connection -> Foxglove WebSocket -> {self.url})')
        print(f'view: {self.url}', flush=True)

    def _add_channel(self, name, type_name):
        """The channel of topic ``name`` of ``type_name`` (its _Topic), or None when the type's
        definition cannot be had."""
        try:
            schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                     data=message_definition(type_name).encode('utf-8'))
        except BagError as exc:
            self.get_logger().error(f'{name}: cannot serve type {type_name}: {exc}')
            return None
        t = _Topic(name, type_name, foxglove.Channel(name, schema=schema, message_encoding='cdr',
                                                     context=self.context_fg))
        self.topics[name] = t
        self.by_channel[t.channel.id()] = t
        return t

    def _discover(self):
        for cid in self.listener.take():
            t = self.by_channel.get(cid)
            if t is not None and t.last is not None:
                t.channel.log(t.last[0], log_time=t.last[1])
        for name, types in self.get_topic_names_and_types():
            if name not in self.wanted:
                continue
            t = self.topics.get(name, False)
            if t is None or (t and t.sub is not None):
                continue                # cannot be served, or already subscribed
            infos = [i for i in self.get_publishers_info_by_topic(name)
                     if (i.node_name, i.node_namespace) != self._me]
            if not infos:
                continue
            type_name = types[0]
            try:
                msg_type = import_message(type_name)
            except (ImportError, AttributeError, BagError) as exc:
                self.get_logger().error(f'{name}: cannot serve type {type_name}: {exc}')
                self.topics[name] = None
                continue
            if t and t.type_name != type_name:
                self.get_logger().warning(f'{name}: published as {type_name}, not '
                                          f'{t.type_name}: a new channel')
                del self.by_channel[t.channel.id()]
                t.channel.close()
                t = False
            if not t:
                t = self._add_channel(name, type_name)
                if t is None:
                    self.topics[name] = None
                    continue
            offers = [profile_to_dict(i.qos_profile) for i in infos if i.topic_type == type_name]
            qos = request_for_offers(offers, depth=self.queue_depth)
            t.latched = qos.durability.name == 'TRANSIENT_LOCAL'
            t.sub = self.create_subscription(msg_type, name, lambda data, t=t: self._on(t, data),
                                             qos, raw=True)
            self.get_logger().info(f'serving {name} [{type_name}]'
                                   f'{" (latched)" if t.latched else ""}')

    def _on(self, t, data):
        now = self.get_clock().now().nanoseconds
        t.count += 1
        if t.latched:
            t.last = (bytes(data), now)
        t.channel.log(bytes(data), log_time=now)

    def destroy_node(self):
        """Stop the WebSocket server, log what was served, then destroy the node."""
        server, self.server = getattr(self, 'server', None), None
        if server is not None:
            server.stop()
            counts = {t.name: t.count for t in self.topics.values() if t is not None}
            print(f'view: served {counts}', flush=True)
        return super().destroy_node()


def main(args=None):
    """Run the view node until Ctrl-C / SIGTERM; 2 when it cannot start (e.g. port in use)."""
    return runtime.run_node(ViewNode, 'view', args, executor=SingleThreadedExecutor)


if __name__ == '__main__':
    sys.exit(main())
