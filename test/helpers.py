"""Helpers shared by the ROS tests: bounded waits that say what they waited for, nodes spun in
this process (:class:`InProcess`), and a live graph with a client (:func:`live_graph`)."""
import contextlib
import os
import threading
import time


def wait_until(predicate, timeout, spin=None, what=None, period=0.01):
    """Wait until ``predicate()`` is truthy; return that value, or raise AssertionError.

    ``spin`` is called between polls with the time to spend: an executor (its ``spin_once``),
    a callable taking seconds (e.g. ``Client.spin``), or None (sleep; for nodes spun by another
    thread or process). The wait is bounded by ``timeout`` s; the error says what was awaited
    (``what``, default the predicate's name) and for how long.
    """
    if spin is not None and hasattr(spin, 'spin_once'):
        executor = spin

        def spin(dt):
            executor.spin_once(timeout_sec=dt)
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            label = what or getattr(predicate, '__name__', repr(predicate))
            raise AssertionError(f'timed out after {timeout:g} s waiting for {label}')
        if spin is not None:
            spin(period)
        else:
            time.sleep(period)


def spin_until_shutdown(executor, context, stop=None):
    """Spin ``executor`` until ``context`` shuts down or the event ``stop`` is set: the body of
    a test's background spin thread (an error while shutting down ends it; any other error is
    raised)."""
    while context.ok() and not (stop is not None and stop.is_set()):
        try:
            executor.spin_once(timeout_sec=0.02)
        except Exception:   # noqa: BLE001 - shutting down
            if not context.ok() or (stop is not None and stop.is_set()):
                return
            raise


class InProcess:
    """Nodes of this process in an rclpy context of their own, spun by one executor in a
    background thread: the test's client node ``cli`` (named ``client_name``) and the nodes
    under test, added with :meth:`add` (made with ``context=self.ctx``) before :meth:`start`.

    :meth:`subscribe` keeps the messages of a topic in ``got[key]`` (under ``lock``; read them
    with :meth:`count` and :meth:`last`); :meth:`close` shuts the executor, the nodes and the
    context down and joins the thread.
    """

    def __init__(self, client_name):
        import rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.cli = rclpy.create_node(client_name, context=self.ctx)
        self.lock = threading.Lock()
        self.got = {}
        self._nodes = []
        self.executor = self.thread = None
        self._stop = threading.Event()

    def add(self, node):
        """Spin ``node`` (a node under test) with the client; returns it."""
        self._nodes.append(node)
        return node

    def keep(self, key):
        """A subscription callback appending each message to ``got[key]``."""
        self.got.setdefault(key, [])

        def cb(msg):
            with self.lock:
                self.got[key].append(msg)
        return cb

    def subscribe(self, key, msg_type, topic, qos):
        """Keep the client's messages on ``topic`` in ``got[key]``."""
        return self.cli.create_subscription(msg_type, topic, self.keep(key), qos)

    def count(self, key):
        with self.lock:
            return len(self.got[key])

    def last(self, key):
        with self.lock:
            return self.got[key][-1]

    def start(self):
        """Start spinning the nodes under test and the client in the background thread."""
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=self.ctx)
        for node in self._nodes + [self.cli]:
            self.executor.add_node(node)
        self.thread = threading.Thread(target=spin_until_shutdown,
                                       args=(self.executor, self.ctx, self._stop), daemon=True)
        self.thread.start()

    def ready(self, predicate, timeout, what):
        """Wait (bounded) until ``predicate()`` holds once started; on a timeout close everything
        first (a harness that failed in ``__init__`` is never closed by its fixture)."""
        try:
            return wait_until(predicate, timeout, what=what)
        except BaseException:
            self.close()
            raise

    def close(self):
        """Stop the spin thread (it must not be waiting on the nodes' entities while they are
        destroyed: rclpy's executor then fails on a guard condition that is gone), shut the
        executor down, destroy the nodes, shut the context down."""
        import rclpy
        try:
            self._stop.set()
            if self.thread is not None:
                self.thread.join(timeout=2.0)
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=1.0)
            for node in self._nodes + [self.cli]:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.ctx)
            if self.thread is not None:
                self.thread.join(timeout=2.0)


def locked_action_client(node, action_type, name):
    """An rclpy ActionClient safe to call from one thread while another spins it.

    rclpy's ActionClient (Jazzy) records a request's sequence number only after sending it. With
    the executor in a background thread, a fast answer (a goal aborted as it arrives) can be
    taken and looked up before that, and is then dropped with 'Ignoring unexpected result
    response': the client waits for a result that never comes. One lock around sending and
    handling closes that window.
    """
    from rclpy.action import ActionClient

    class LockedActionClient(ActionClient):
        def __init__(self, *args, **kwargs):
            self._race_lock = threading.RLock()
            super().__init__(*args, **kwargs)

        def send_goal_async(self, *args, **kwargs):
            with self._race_lock:
                return super().send_goal_async(*args, **kwargs)

        def _get_result_async(self, goal_handle):
            with self._race_lock:
                return super()._get_result_async(goal_handle)

        def _cancel_goal_async(self, goal_handle):
            with self._race_lock:
                return super()._cancel_goal_async(goal_handle)

        async def execute(self, taken_data):
            with self._race_lock:
                return await super().execute(taken_data)

    return LockedActionClient(node, action_type, name)


@contextlib.contextmanager
def live_graph(nodes, log_dir, name, params=None, startup=120.0, ready=None, **client_kw):
    """A Graph of ``nodes`` (processes, logs in ``log_dir``) on this session's ROS_DOMAIN_ID,
    localhost only, and a ``ros.graph.Client`` called ``name`` in an rclpy context of its own
    (``client_kw`` go to it; ``client.graph`` is the Graph). Yields the client once
    ``ready(client)`` holds (default: the planner answers, ``Client.wait_ready``) within
    ``startup`` s, else fails the test with the planner's log. On exit the client, the context
    and every node are shut down, and every node must have exited."""
    import pytest
    import rclpy

    from trajectory_planner.ros.graph import Client, Graph, private_env
    g = Graph(list(nodes), env=private_env(os.environ['ROS_DOMAIN_ID']), log_dir=log_dir,
              params=params)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    client = None
    try:
        g.start()
        client = Client(name=name, context=ctx, **client_kw)
        client.graph = g
        up = client.wait_ready(timeout=startup) if ready is None else ready(client, startup)
        if not up:
            pytest.fail(f'graph not ready in {startup:g} s; dead: {g.dead()}; planner log:\n'
                        f'{g.log_tail("planner")}')
        yield client
    finally:
        try:
            if client is not None:
                client.close()
            rclpy.try_shutdown(context=ctx)
        finally:
            codes = g.stop(timeout=5.0)
        assert all(c is not None for c in codes.values()), codes
