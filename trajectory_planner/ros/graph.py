"""Start and stop the graph's nodes as separate processes (for ``demo``, tests and benchmarks).

Each node runs as ``python -c 'from trajectory_planner.ros.<node> import main; main()' --ros-args
--params-file FILE -p k:=v ...`` in its own process group, with the environment of
:func:`private_env`: a ROS_DOMAIN_ID of its own (reserved with :func:`reserve_domain_id` unless
one is set) and localhost-only discovery, so that runs on one machine do not see each other.
:meth:`Graph.stop` ends every process with SIGINT (the nodes finish cleanly, the recorder closes
its bag), then SIGTERM, then SIGKILL, each step bounded in time.
Nothing here waits without a timeout.

Example::

    with Graph(['planner', 'sim_arm'], params_file='config/params.yaml') as g:
        ...                     # talk to the nodes with rclpy in this process (same env)
    print(g.returncodes)
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from ..cdr import header_stamp

NODES = ('planner', 'sim_arm', 'kinematics', 'recorder', 'replay', 'view')


def default_params_file():
    """The package's config/params.yaml (source checkout or installed share/ directory)."""
    here = Path(__file__).resolve().parents[2] / 'config' / 'params.yaml'
    if here.exists():
        return str(here)
    installed = Path(sys.prefix) / 'share' / 'trajectory_planner' / 'config' / 'params.yaml'
    return str(installed) if installed.exists() else None


DOMAIN_IDS = range(0, 102)
"""ROS_DOMAIN_IDs handed out here. Under Fast DDS' default port mapping (7400 + 250 * id + ...)
ids above 101 put a participant's ports into the Linux ephemeral range (32768-60999), where they
collide with ports the kernel hands out to other sockets."""

_reserved = {}          # domain id -> open lock file descriptor, held until this process exits


def _lock_dir():
    import tempfile
    path = Path(tempfile.gettempdir()) / f'trajectory_planner-domains-{os.getuid()}'
    path.mkdir(mode=0o700, exist_ok=True)
    return path


def _try_lock(domain_id):
    """Take the machine-wide lock of ``domain_id`` for this process; False when another has it."""
    import fcntl
    fd = os.open(_lock_dir() / f'{domain_id}.lock', os.O_CREAT | os.O_RDWR, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False
    _reserved[domain_id] = fd       # not inherited by children (Python fds are non-inheritable)
    return True


def reserve_domain_id(preferred=None):
    """A ROS_DOMAIN_ID in 0..101 that no process on this machine (this one included) has
    reserved yet.

    The reservation is an ``flock`` on a file in the temp directory, held until this process
    exits, so concurrent test runs, demos and benchmarks each get their own domain. The probe
    starts at an offset derived from the pid and prefers 1..101 (0 is every other ROS user's
    default). ``preferred`` (e.g. a ROS_DOMAIN_ID the user set) is returned as is, and reserved
    when it is free so that later calls in other processes avoid it. Without a usable temp
    directory the pid-derived id is returned unreserved.
    """
    if preferred is not None:
        preferred = int(preferred)
        try:
            if preferred in DOMAIN_IDS and preferred not in _reserved:
                _try_lock(preferred)
        except OSError:
            pass
        return preferred
    ids = [d for d in DOMAIN_IDS if d != 0]
    start = os.getpid() % len(ids)
    candidates = ids[start:] + ids[:start] + [0]
    try:
        for domain_id in candidates:
            if domain_id not in _reserved and _try_lock(domain_id):
                return domain_id
    except OSError:
        return candidates[0]
    raise RuntimeError(f'every ROS_DOMAIN_ID in {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} is '
                       f'reserved by another process (locks in {_lock_dir()})')


def private_env(domain_id=None, base=None):
    """Environment for an isolated graph: own ROS_DOMAIN_ID and localhost-only discovery.

    ``domain_id`` None keeps ROS_DOMAIN_ID when the environment sets one, else reserves a free
    one in 0..101 with :func:`reserve_domain_id` (held while this process lives; the test
    suite's conftest reserves its session's id the same way, so the two do not collide).
    """
    env = dict(os.environ if base is None else base)
    if domain_id is None:
        domain_id = env.get('ROS_DOMAIN_ID') or reserve_domain_id()
    env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def node_command(name, params_file=None, params=None, remap=None, ros_args=()):
    """argv that runs node ``name`` with a params file, ``-p`` overrides and ``-r`` remaps."""
    code = (f'import sys; from trajectory_planner.ros.{name} import main; '
            f'sys.exit(main() or 0)')
    argv = [sys.executable, '-c', code, '--ros-args']
    if params_file:
        argv += ['--params-file', str(params_file)]
    for key, value in (params or {}).items():
        argv += ['-p', f'{key}:={_param_text(value)}']
    for src, dst in (remap or {}).items():
        argv += ['-r', f'{src}:={dst}']
    argv += list(ros_args)
    return argv


def _param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    return str(value)


class Graph:
    """A set of node processes started together and stopped together.

    Parameters
    ----------
    nodes : sequence of str
        Node modules under ``trajectory_planner.ros`` (see :data:`NODES`).
    params_file : str, optional
        ``--params-file`` for every node (default: :func:`default_params_file`).
    params : dict, optional
        ``{node: {name: value}}`` overrides passed as ``-p name:=value``.
    remap : dict, optional
        ``{node: {from: to}}`` remappings.
    env : dict, optional
        Environment (default :func:`private_env`); ``self.env`` is what the processes got.
    log_dir : str, optional
        Each node's stdout/stderr go to ``<log_dir>/<node>.log`` (default: a pipe that is
        discarded, so that logs cannot block a child).
    """

    def __init__(self, nodes=('planner', 'sim_arm', 'kinematics'), params_file=None, params=None,
                 remap=None, env=None, log_dir=None):
        self.nodes = list(nodes)
        self.params_file = params_file if params_file is not None else default_params_file()
        self.params = params or {}
        self.remap = remap or {}
        self.env = env if env is not None else private_env()
        self.log_dir = Path(log_dir) if log_dir else None
        self.procs = {}
        self.returncodes = {}
        self._logs = []

    def start(self):
        """Start every node; returns self."""
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        for name in self.nodes:
            argv = node_command(name, self.params_file, self.params.get(name),
                                self.remap.get(name))
            if self.log_dir:
                out = open(self.log_dir / f'{name}.log', 'wb')    # noqa: SIM115 - closed in stop
                self._logs.append(out)
            else:
                out = subprocess.DEVNULL
            self.procs[name] = subprocess.Popen(argv, env=self.env, stdout=out,
                                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                                start_new_session=True)
        return self

    def dead(self):
        """{name: returncode} of the nodes that have already exited."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def log_tail(self, name, lines=20):
        """Last lines of a node's log (empty without ``log_dir``)."""
        if not self.log_dir:
            return ''
        path = self.log_dir / f'{name}.log'
        if not path.exists():
            return ''
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])

    def signal(self, name, sig):
        """Send ``sig`` to one node's process group."""
        p = self.procs[name]
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout=5.0, order=None):
        """SIGINT every node, then SIGTERM, then SIGKILL; each step waits at most ``timeout``.
        Before SIGKILL, SIGUSR1 has a node's stacks written to its log (see runtime.run_node).

        ``order`` (node names) are interrupted first, one after the other (e.g. the recorder
        last so that it sees everything). Returns {name: returncode}.
        """
        names = [n for n in (order or []) if n in self.procs]
        names += [n for n in self.procs if n not in names]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [n for n in names if self.procs[n].poll() is None]
            if not alive:
                break
            if sig == signal.SIGKILL:          # first the stacks of what did not stop, for its log
                for n in alive:
                    self.signal(n, signal.SIGUSR1)
                time.sleep(0.5)
            for n in alive:
                self.signal(n, sig)
            deadline = time.monotonic() + timeout
            for n in alive:
                try:
                    self.procs[n].wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for n, p in self.procs.items():
            if p.poll() is None:                 # SIGKILL did not take (should not happen)
                try:
                    p.wait(1.0)
                except subprocess.TimeoutExpired:
                    pass
            self.returncodes[n] = p.returncode
        for f in self._logs:
            f.close()
        self._logs = []
        return dict(self.returncodes)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False


def wait_for(condition, timeout, spin=None, period=0.01):
    """Call ``spin(period)`` (or sleep) until ``condition()`` is true or ``timeout`` s pass.

    Returns the last value of ``condition()``.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return value
        if spin is not None:
            spin(period)
        else:
            time.sleep(period)


class Client:
    """An rclpy node that talks to a running graph: send goals/waypoints, wait for results.

    Keeps every ``planned_trajectory``, ``joint_command``, ``joint_states``, ``ee_pose`` and
    ``/diagnostics`` message it receives (lists in ``self.msgs``, with receive times in
    ``self.recv``). Call from one thread; every wait is bounded. Needs ``rclpy.init()`` first
    (``context`` optional).
    """

    TOPICS = ('planned_trajectory', 'joint_command', 'joint_states', 'ee_pose', 'diagnostics')

    def __init__(self, name='tp_client', planner='planner', context=None, keep_commands=True,
                 raw_plans=False, raw=()):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        self._rclpy = rclpy
        self.node = rclpy.create_node(name, context=context)
        self.planner = planner
        self.msgs = {k: [] for k in self.TOPICS}
        self.recv = {k: [] for k in self.TOPICS}
        self.JointState = JointState
        self.JointTrajectory = JointTrajectory
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sub = self.node.create_subscription
        # raw: topics kept serialized (receipt times without the Python deserialization: ~10 us
        # per plan point, tens of us per message); message(key, i) decodes on demand, stamp(key,
        # i) reads the header stamp from the bytes. raw_plans=True is raw=('planned_trajectory',)
        self.raw = set(raw) | ({'planned_trajectory'} if raw_plans else set())
        unknown = self.raw - {'planned_trajectory', 'joint_command', 'joint_states'}
        if unknown:
            raise ValueError(f'raw: only planned_trajectory, joint_command, joint_states can be '
                             f'kept serialized, not {sorted(unknown)}')
        self._types = {'planned_trajectory': JointTrajectory, 'joint_command': JointTrajectory,
                       'joint_states': JointState}
        self.raw_plans = 'planned_trajectory' in self.raw
        sub(JointTrajectory, 'planned_trajectory', self._keeper('planned_trajectory'), latched,
            raw=self.raw_plans)
        if keep_commands:
            sub(JointTrajectory, 'joint_command', self._keeper('joint_command'), 100,
                raw='joint_command' in self.raw)
        sub(JointState, 'joint_states', self._keeper('joint_states'), qos_profile_sensor_data,
            raw='joint_states' in self.raw)
        sub(PoseStamped, 'ee_pose', self._keeper('ee_pose'), qos_profile_sensor_data)
        sub(DiagnosticArray, '/diagnostics', self._keeper('diagnostics'), 100)
        self.goal_pub = self.node.create_publisher(JointState, 'goal', 10)
        self.waypoints_pub = self.node.create_publisher(JointTrajectory, 'waypoints', 10)
        from nav_msgs.msg import Path
        self.PoseStamped, self.Path = PoseStamped, Path
        self.ee_goal_pub = self.node.create_publisher(PoseStamped, 'ee_goal', 10)
        self.ee_path_pub = self.node.create_publisher(Path, 'ee_path', 10)
        # Trigger clients made now, not at the first call: a server drops the response to a
        # client whose reply reader it has not matched yet (rmw_fastrtps waits 100 ms for it)
        self._triggers = {}
        for service in (f'/{planner}/cancel', 'sim_arm/reset'):
            self._trigger_client(service)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)

    def _trigger_client(self, service):
        from std_srvs.srv import Trigger
        if service not in self._triggers:
            self._triggers[service] = self.node.create_client(Trigger, service)
        return self._triggers[service]

    def _keeper(self, key):
        store, times = self.msgs[key], self.recv[key]

        def keep(msg):
            store.append(msg)
            times.append(time.monotonic())
        return keep

    def message(self, key, i):
        """The i-th message received on ``key``, decoded (and kept decoded) if it was raw."""
        m = self.msgs[key][i]
        if isinstance(m, (bytes, bytearray)):
            from rclpy.serialization import deserialize_message
            m = self.msgs[key][i] = deserialize_message(m, self._types[key])
        return m

    def stamp(self, key, i):
        """Header stamp (s) of the i-th message on ``key``; read from the bytes if raw."""
        m = self.msgs[key][i]
        if isinstance(m, (bytes, bytearray)):
            return header_stamp(m)
        return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9

    def plan(self, i):
        """The i-th planned_trajectory received, as a message (decoded when raw)."""
        return self.message('planned_trajectory', i)

    def spin(self, duration):
        """Process callbacks for ``duration`` seconds."""
        end = time.monotonic() + duration
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def wait(self, condition, timeout):
        """Spin until ``condition()`` is true or ``timeout`` s pass; returns its last value."""
        return wait_for(condition, timeout, self.spin)

    def first_stamped(self, key, t, since=0):
        """Index of the first message on ``key`` (from message ``since`` on) whose header stamp is
        at or after ``t`` (s, ROS time), or None. The topics' stamps increase, so the search
        runs backwards from the newest message and stops at the first one stamped before t."""
        n = len(self.msgs[key])
        first = None
        for i in range(n - 1, since - 1, -1):
            if self.stamp(key, i) < t:
                break
            first = i
        return first

    def wait_stamped(self, key, t, timeout):
        """Spin until a message on ``key`` stamped at or after ``t`` (s) has arrived; returns
        the index of the first such message, or None after ``timeout`` s."""
        def found():
            i = self.first_stamped(key, t)
            return None if i is None else (i,)         # index 0 is an answer too
        result = self.wait(found, timeout)
        return result[0] if result else None

    def wait_command_after(self, t, timeout=5.0):
        """Spin until a ``joint_command`` stamped at or after ``t`` (s, the planner's clock: a
        plan's header stamp plus its duration is the plan's end) has arrived; returns its index,
        or None after ``timeout`` s."""
        return self.wait_stamped('joint_command', t, timeout)

    def now(self):
        """This node's ROS clock (s), comparable to the stamps of the graph's messages."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def statuses(self, since=0, what=None):
        """(index, DiagnosticStatus) of the planner's reports after message ``since``."""
        out = []
        prefix = f'{self.planner}: '
        for i, arr in enumerate(self.msgs['diagnostics'][since:], start=since):
            for st in arr.status:
                if st.name.startswith(prefix) and (what is None or
                                                   st.name == prefix + what):
                    out.append((i, st))
        return out

    def wait_ready(self, timeout=20.0, subscribers=1):
        """Wait until the planner reports fresh joint_states and ``goal``/``waypoints`` have
        ``subscribers`` matched subscriptions. Returns True when ready."""
        def ready():
            if self.goal_pub.get_subscription_count() < subscribers or \
                    self.waypoints_pub.get_subscription_count() < subscribers:
                return False
            for _, st in reversed(self.statuses(what='status')):
                return any(kv.key == 'ready' and kv.value == 'true' for kv in st.values)
            return False
        return bool(self.wait(ready, timeout))

    def _send(self, publisher, msg, what, timeout):
        n_plan, n_diag = len(self.msgs['planned_trajectory']), len(self.msgs['diagnostics'])
        t_sent = time.monotonic()
        ros_sent = self.node.get_clock().now().nanoseconds
        publisher.publish(msg)

        def outcome():
            # a plan made for this request is stamped (its t0) after the request was sent; an
            # older one can still arrive late: the latched plan of an earlier request
            plans = self.msgs['planned_trajectory']
            for i in range(n_plan, len(plans)):
                st = self.plan(i).header.stamp          # decodes a raw (benchmark) message
                if st.sec * 10 ** 9 + st.nanosec >= ros_sent:
                    return ('plan', i)
            for _, st in self.statuses(n_diag, what):
                if st.message.startswith('rejected'):
                    return st.message
            return None
        result = self.wait(outcome, timeout)
        if isinstance(result, tuple):
            i = result[1]
            return self.plan(i), None, self.recv['planned_trajectory'][i] - t_sent
        return None, result or f'no planned_trajectory within {timeout:g} s', None

    def send_goal(self, joint_names, q, timeout=5.0):
        """Publish a goal; returns (planned_trajectory msg or None, rejection or None, latency)."""
        msg = self.JointState(name=list(joint_names), position=[float(x) for x in q])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        return self._send(self.goal_pub, msg, 'goal', timeout)

    def send_waypoints(self, msg, timeout=5.0):
        """Publish a JointTrajectory on ``waypoints``; returns like :meth:`send_goal`."""
        return self._send(self.waypoints_pub, msg, 'waypoints', timeout)

    def _pose(self, position, quaternion=None, frame_id='base_link'):
        msg = self.PoseStamped()
        msg.header.frame_id = frame_id
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = \
            (float(v) for v in position)
        q = (0.0, 0.0, 0.0, 0.0) if quaternion is None else quaternion
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        return msg

    def _matched(self, publisher, timeout=2.0):
        return self.wait(lambda: publisher.get_subscription_count() > 0, timeout)

    def send_ee_goal(self, position, quaternion=None, timeout=5.0):
        """Publish an ``ee_goal`` (PoseStamped; quaternion x y z w, None = orientation not
        given, sent as all zeros); returns like :meth:`send_goal`."""
        self._matched(self.ee_goal_pub)
        return self._send(self.ee_goal_pub, self._pose(position, quaternion), 'ee_goal', timeout)

    def send_ee_path(self, poses, timeout=5.0):
        """Publish an ``ee_path`` (nav_msgs/Path) through ``poses``: positions or
        (position, quaternion) pairs; returns like :meth:`send_goal`."""
        msg = self.Path()
        msg.header.frame_id = 'base_link'
        for p in poses:
            pos, quat = (p if len(p) == 2 and len(p[0]) == 3 else (p, None))
            msg.poses.append(self._pose(pos, quat))
        self._matched(self.ee_path_pub)
        return self._send(self.ee_path_pub, msg, 'ee_path', timeout)

    def last_state(self):
        """(q, qd) of the latest joint_states as arrays, or None."""
        import numpy as np
        if not self.msgs['joint_states']:
            return None
        m = self.message('joint_states', -1)
        return np.array(m.position), np.array(m.velocity) if len(m.velocity) else None

    def wait_settled(self, q_goal, joint_names, timeout, tol=1e-3, vel_tol=1e-2):
        """Wait until joint_states is within ``tol`` of q_goal (by name) with |qd| < vel_tol."""
        import numpy as np
        goal = dict(zip(joint_names, q_goal))

        def settled():
            if not self.msgs['joint_states']:
                return False
            m = self.message('joint_states', -1)
            try:
                err = max(abs(p - goal[n]) for n, p in zip(m.name, m.position))
            except KeyError:
                return False
            vel = np.abs(np.asarray(m.velocity)).max() if len(m.velocity) else 0.0
            return err < tol and vel < vel_tol
        return bool(self.wait(settled, timeout))

    def call_trigger(self, service, timeout=5.0):
        """Call a std_srvs/Trigger service; returns the response or None on timeout."""
        from std_srvs.srv import Trigger
        cli = self._trigger_client(service)
        if not self.wait(cli.service_is_ready, timeout):
            return None
        future = cli.call_async(Trigger.Request())
        self.wait(future.done, timeout)
        return future.result() if future.done() else None

    def close(self):
        """Destroy the node and the executor."""
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
