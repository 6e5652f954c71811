"""Spinning helpers shared by the nodes' ``main()``.

:func:`make_executor` picks the executor (rclpy's EventsExecutor where available: a third of the
dispatch cost) and :func:`spin` runs a node until shutdown. When SIGINT/SIGTERM shut the context
down while the executor is taking a message, rclpy can raise a ``RuntimeError`` from the message
conversion instead of ``ExternalShutdownException`` (seen with the PyPI Jazzy wheels). These
helpers turn such an error into the shutdown it is, so that ``main()``'s usual
``except (KeyboardInterrupt, ExternalShutdownException)`` ends the node cleanly with exit code 0.
An error while the context is still running is re-raised unchanged.
"""

import os

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

#: Environment variable choosing the nodes' executor: ``events`` (default where this rclpy has
#: it) or ``single`` (rclpy's SingleThreadedExecutor).
EXECUTOR_ENV = 'TRAJECTORY_PLANNER_EXECUTOR'


def make_executor(context=None):
    """The executor the nodes spin in: rclpy's EventsExecutor where available, else
    SingleThreadedExecutor (or that one when ``$TRAJECTORY_PLANNER_EXECUTOR`` is ``single``).

    The EventsExecutor (``rclpy.experimental``, C++) dispatches a callback for about a third of
    the CPU time of the Python SingleThreadedExecutor (measured here: 160 vs 430 us per timer
    callback on this 2-core machine); the planner's 200 Hz setpoint stream and its 100 Hz
    joint_states then cost a quarter of the CPU, and a goal waits less behind them.
    """
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    if choice not in ('events', 'single'):
        raise ValueError(f'{EXECUTOR_ENV}={choice!r}: expected events or single')
    if choice == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(node, executor=None, until=None):
    """Spin ``node`` until its context shuts down (or ``until()`` is true).

    Loops over ``spin_once`` with a short timeout rather than calling ``executor.spin()``
    (the EventsExecutor's ``spin()`` in the Jazzy wheels busy-waits and does not return on
    shutdown). A message take that races the shutdown raises ExternalShutdownException, like
    any other shutdown (see :func:`spin_once`).
    """
    executor = make_executor(node.context) if executor is None else executor
    executor.add_node(node)
    try:
        while node.context.ok() and not (until is not None and until()):
            spin_once(executor, node.context, 0.1)
    finally:
        executor.remove_node(node)
        executor.shutdown()
    if not node.context.ok():
        raise ExternalShutdownException()


def run_node(make_node, name, args=None):
    """The ``main()`` of a node: init rclpy, build the node with ``make_node()``, spin it until
    Ctrl-C, SIGTERM or shutdown, and clean up. Returns the exit code: 0, or 2 with
    ``<name>: cannot start: <reason>`` on stderr when the executor or the node cannot be made
    (bad parameters, an unknown robot, an unreadable robot file). Errors while spinning are
    bugs and propagate.
    """
    import sys

    import rclpy
    from rclpy.exceptions import ParameterException

    rclpy.init(args=args)
    node = None
    try:
        try:
            executor = make_executor()
            node = make_node()
        except (ParameterException, ValueError, OSError) as exc:
            print(f'{name}: cannot start: {exc}', file=sys.stderr, flush=True)
            return 2
        quiet_gc()
        spin(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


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
