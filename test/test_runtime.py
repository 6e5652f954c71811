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
