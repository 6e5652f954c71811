"""ros.runtime: a take that fails because the context is shutting down is a shutdown."""
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import ExternalShutdownException  # noqa: E402

from trajectory_planner.ros import runtime  # noqa: E402


class _Ctx:
    def __init__(self, ok):
        self._ok = ok

    def ok(self):
        return self._ok


class _Executor:
    def spin_once(self, timeout_sec=None):
        raise RuntimeError('Unable to convert call argument 0 to Python object')


def test_runtime_error_during_shutdown_becomes_external_shutdown():
    with pytest.raises(ExternalShutdownException):
        runtime.spin_once(_Executor(), _Ctx(False), 0.1)


def test_runtime_error_while_running_is_raised():
    with pytest.raises(RuntimeError, match='Unable to convert'):
        runtime.spin_once(_Executor(), _Ctx(True), 0.1)


def test_executor_choice_follows_the_environment(monkeypatch):
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        monkeypatch.setenv(runtime.EXECUTOR_ENV, 'single')
        assert isinstance(runtime.make_executor(context), SingleThreadedExecutor)
        monkeypatch.setenv(runtime.EXECUTOR_ENV, 'events')
        ex = runtime.make_executor(context)
        try:
            from rclpy.experimental import EventsExecutor  # noqa: F401
        except ImportError:
            assert isinstance(ex, SingleThreadedExecutor)     # this rclpy has no EventsExecutor
        else:
            assert type(ex).__name__ == 'EventsExecutor'
        ex.shutdown()
        monkeypatch.setenv(runtime.EXECUTOR_ENV, 'multi')
        with pytest.raises(ValueError, match='expected events or single'):
            runtime.make_executor(context)
    finally:
        rclpy.try_shutdown(context=context)


def test_spin_returns_when_asked_and_raises_on_shutdown():
    import threading
    import time
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('runtime_spin_probe', context=context)
    # bounds: spin() returns by itself after 30 s; a watchdog shuts the context down after 30 s
    # (the test then fails: the shutdown did not come from the node's timer)
    watchdog = threading.Timer(30.0, lambda: rclpy.try_shutdown(context=context))
    watchdog.daemon = True
    watchdog.start()
    try:
        ticks = []
        node.create_timer(0.01, lambda: ticks.append(1))
        deadline = time.monotonic() + 30.0
        runtime.spin(node, runtime.make_executor(context),
                     until=lambda: len(ticks) >= 3 or time.monotonic() > deadline)
        assert len(ticks) >= 3
        by_timer = []

        def shut_down():
            by_timer.append(True)
            rclpy.try_shutdown(context=context)
        node.create_timer(0.05, shut_down)
        with pytest.raises(ExternalShutdownException):
            runtime.spin(node, runtime.make_executor(context))
        assert by_timer, 'the context was shut down by the watchdog, not by the node\'s timer'
    finally:
        watchdog.cancel()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('node', ['planner', 'kinematics', 'sim_arm'])
def test_a_node_that_cannot_start_says_why_and_exits_2(node):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, '-c', f'import sys; from trajectory_planner.ros.{node} '
                        f'import main; sys.exit(main())', '--ros-args', '-p', 'robot:=no_such'],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert f"{node}: cannot start: unknown robot 'no_such'" in r.stderr


_STUCK_NODE = """
import sys, time
from rclpy.node import Node
from trajectory_planner.ros import runtime
runtime.TEARDOWN_TIMEOUT = 0.5
class Stuck(Node):
    def __init__(self):
        super().__init__('stuck')
        self.exit_status = int(sys.argv[1])
    def destroy_node(self):
        time.sleep(60)          # as rcl_node_fini was seen to hang: without the GIL
sys.exit(runtime.run_node(Stuck, 'stuck', until=lambda node: True))
"""


@pytest.mark.parametrize('status', [0, 3])
def test_a_teardown_that_hangs_ends_with_the_nodes_status_and_says_where(status):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, '-c', _STUCK_NODE, str(status)], capture_output=True,
                       text=True, timeout=50)        # the sleep would hold it 60 s
    assert r.returncode == status, r.stderr
    assert f'stuck: the teardown did not finish in 0.5 s; exiting without it (status {status})' \
        in r.stderr
    assert 'in destroy_node' in r.stderr               # the stack of where it was


def test_a_teardown_watchdog_that_is_cancelled_does_not_fire():
    fired = []
    timer = runtime.exit_if_stuck('x', lambda: fired.append(1) or 0, timeout=0.2)
    timer.cancel()
    timer.join(2.0)             # the timer's thread has ended: it can no longer fire
    assert not timer.is_alive() and not fired


class _FakeNode:
    def __init__(self, context):
        self.context = context


class _FailingExecutor(_Executor):
    def add_node(self, node):
        pass

    def remove_node(self, node):
        pass

    def shutdown(self):
        pass


def test_a_runtime_error_that_the_shutdown_follows_is_the_shutdown(monkeypatch):
    # what a SIGINT does to the Jazzy wheels' EventsExecutor: the wait fails with a
    # RuntimeError, and rclpy's handler takes the context down from another thread a moment
    # later (seen: planner and kinematics exiting 1 at a demo's end)
    import threading
    monkeypatch.setattr(runtime, 'SHUTDOWN_GRACE', 5.0)
    ctx = _Ctx(True)
    timer = threading.Timer(0.05, lambda: setattr(ctx, '_ok', False))
    timer.start()
    try:
        with pytest.raises(ExternalShutdownException):
            runtime.spin(_FakeNode(ctx), _FailingExecutor())
    finally:
        timer.cancel()


def test_a_runtime_error_without_a_shutdown_is_raised(monkeypatch):
    monkeypatch.setattr(runtime, 'SHUTDOWN_GRACE', 0.05)
    with pytest.raises(RuntimeError, match='Unable to convert'):
        runtime.spin(_FakeNode(_Ctx(True)), _FailingExecutor())
