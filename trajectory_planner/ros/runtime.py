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
