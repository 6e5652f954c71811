"""Helpers shared by the ROS tests: bounded waits that say what they waited for."""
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


def spin_until_shutdown(executor, context):
    """Spin ``executor`` until ``context`` shuts down: the body of a test's background spin
    thread (an error while shutting down ends it; any other error is raised)."""
    while context.ok():
        try:
            executor.spin_once(timeout_sec=0.02)
        except Exception:   # noqa: BLE001 - shutting down
            if not context.ok():
                return
            raise
