"""Spinning helpers shared by the nodes' ``main()``.

When SIGINT/SIGTERM shut the context down while the executor is taking a message, rclpy can
raise a ``RuntimeError`` from the message conversion instead of ``ExternalShutdownException``
(seen with the PyPI Jazzy wheels). These helpers turn such an error into the shutdown it is, so
that ``main()``'s usual ``except (KeyboardInterrupt, ExternalShutdownException)`` ends the node
cleanly with exit code 0. An error while the context is still running is re-raised unchanged.
"""

import rclpy
from rclpy.executors import ExternalShutdownException


def spin(node):
    """``rclpy.spin(node)`` with shutdown races reported as ExternalShutdownException."""
    try:
        rclpy.spin(node)
    except RuntimeError:
        if node.context.ok():
            raise
        raise ExternalShutdownException() from None


def spin_once(executor, context, timeout_sec):
    """``executor.spin_once(timeout_sec)`` with shutdown races reported the same way."""
    try:
        executor.spin_once(timeout_sec=timeout_sec)
    except RuntimeError:
        if context.ok():
            raise
        raise ExternalShutdownException() from None


def quiet_gc(threshold0=20000):
    """Keep garbage-collector pauses out of the planning latency.

    Freezes every object alive now (modules, numpy/scipy/rclpy state: gc.freeze) so that no
    collection traverses them again, and collects the youngest generation less often. A full
    collection over those objects took 20-40 ms: it was the p99 of the planner's goal -> plan
    latency, and in sim_arm a collection blocks the control thread (same GIL). Memory is
    freed by reference counting as before; only cycles wait longer.
    """
    import gc
    gc.collect()
    gc.freeze()
    _, t1, t2 = gc.get_threshold()
    gc.set_threshold(threshold0, t1, t2)
