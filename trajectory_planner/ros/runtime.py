"""The nodes' ``main()``: :func:`run_node`, and the executor and spinning helpers under it.

:func:`run_node` is every node's ``main()`` (init, build, spin, clean shutdown, exit code);
:func:`make_executor` picks the executor (rclpy's EventsExecutor where available),
:func:`spin` runs a node until shutdown and :class:`BackgroundSpin` spins one in a thread.
When SIGINT/SIGTERM shut the context down while the executor is taking a message, rclpy can
raise a ``RuntimeError`` from the message conversion instead of ``ExternalShutdownException``;
these helpers turn such an error into the shutdown it is, so that ``main()`` ends the node
cleanly with exit code 0. An error while the context is still running is re-raised unchanged.
"""

import faulthandler
import gc
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

try:
    from rclpy.experimental import EventsExecutor
except ImportError:                     # an rclpy without it: SingleThreadedExecutor only
    EventsExecutor = None

#: Environment variable choosing the nodes' executor: ``events`` (default where this rclpy has
#: it) or ``single`` (rclpy's SingleThreadedExecutor).
EXECUTOR_ENV = 'TRAJECTORY_PLANNER_EXECUTOR'


def make_executor(context=None):
    """The executor the nodes spin in: rclpy's EventsExecutor where available, else
    SingleThreadedExecutor (or that one when ``$TRAJECTORY_PLANNER_EXECUTOR`` is ``single``).

    The EventsExecutor (``rclpy.experimental``, C++) dispatches a callback for a fraction of
    the CPU time of the Python SingleThreadedExecutor. The latter's wait loop holds the GIL long
    enough to stall the planner's setpoint stream thread and doubles the planner's goal latency
    (benchmarks/graph.py).
    """
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    if choice not in ('events', 'single'):
        raise ValueError(f'{EXECUTOR_ENV}={choice!r}: expected events or single')
    if choice == 'events' and EventsExecutor is not None:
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
            try:
                spin_once(executor, node.context, 0.1)
            except RuntimeError:
                # the Jazzy wheels' EventsExecutor can fail a callback's argument conversion when
                # SIGINT/SIGTERM interrupts its wait; after a requested stop that is the stop.
                # rclpy's own handler shuts the context down from another thread a moment
                # later: wait for that (or for ``until``) before calling it an error
                if not _stopping(node.context, until, SHUTDOWN_GRACE):
                    raise
                break
    finally:
        executor.remove_node(node)
        executor.shutdown()
    if not node.context.ok():
        raise ExternalShutdownException()


#: Seconds a RuntimeError out of the executor waits for the shutdown it may be part of.
SHUTDOWN_GRACE = 1.0


def _stopping(context, until, grace):
    """True once ``context`` is down or ``until()`` holds, within ``grace`` seconds."""
    deadline = time.monotonic() + grace
    while True:
        if not context.ok() or (until is not None and until()):
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)


#: What makes a node unable to start: bad parameters, an unknown robot, an unreadable file.
START_ERRORS = (ParameterException, ValueError, OSError)


def run_node(make_node, name, args=None, *, executor=make_executor, until=None, work=None,
             flag_signals=None, errors=(), freeze_gc=True):
    """The ``main()`` of a node: init rclpy, build the node with ``make_node()``, spin it until
    Ctrl-C, SIGTERM or shutdown, and clean up (``destroy_node``, ``try_shutdown``).

    Returns the exit code: 0, or 2 with ``<name>: cannot start: <reason>`` on stderr when the
    executor or the node cannot be made (:data:`START_ERRORS`), or 2 with ``<name>: error:
    <reason>`` for one of ``errors`` raised while running, or the node's own ``exit_status``
    when it sets one (the recorder's 3: the disk refused a write). Other errors are bugs and
    propagate.

    ``executor``: makes the executor (no arguments); the recorder and replay pass rclpy's
    SingleThreadedExecutor (raw subscriptions fail in the EventsExecutor of the Jazzy wheels).
    ``until(node)``: also stop spinning when it returns true. ``work(node)``: run in the main
    thread while the node spins in a background thread; the node ends when it returns.
    ``flag_signals`` (default: when there is no ``work``): SIGINT/SIGTERM only set a flag that
    the spin loop checks between callbacks (within 0.1 s), instead of rclpy's handlers raising
    KeyboardInterrupt wherever the main thread is: inside a callback, or inside the
    conversion of a message the executor is taking, which the Jazzy wheels then turn into a
    TypeError or RuntimeError ('Unable to convert function return value to a Python type', the
    planner's exit 1 after 60 s of preempting goals). ``freeze_gc``: :func:`quiet_gc` once the
    node is built.
    """
    if flag_signals is None:
        flag_signals = work is None
    # a node that does not stop can be asked where it is: SIGUSR1 writes every thread's stack
    # to stderr (its log; Graph.stop does so before it kills a node)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    signalled = []
    previous = {}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO if flag_signals
               else None)
    if flag_signals:
        def on_signal(signum, frame):
            signalled.append(signum)
        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = background = None
    status = 0
    try:
        try:
            ex = executor()
            node = make_node()
        except START_ERRORS as exc:
            print(f'{name}: cannot start: {exc}', file=sys.stderr, flush=True)
            status = 2
            return status
        if freeze_gc:
            quiet_gc()
        if work is not None:
            background = BackgroundSpin(node, ex)
            work(node)
        else:
            spin(node, ex, until=lambda: bool(signalled) or (until is not None and until(node)))
    except errors as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if background is not None:
            background.stop()
        code = status          # (the recorder may set its exit_status while it finishes the bag)
        watchdog = exit_if_stuck(name, lambda: code or int(getattr(node, 'exit_status', 0) or 0))
        if node is not None:
            node.destroy_node()
            status = status or int(getattr(node, 'exit_status', 0) or 0)
        rclpy.try_shutdown()
        watchdog.cancel()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return status


#: Seconds the teardown (destroy_node: the node's own part, e.g. the recorder finishing its bag,
#: then the middleware's; rclpy shutdown) may take before the process exits without it. It takes
#: milliseconds; Graph.stop gives a node 10 s before SIGKILL.
TEARDOWN_TIMEOUT = 3.0


def exit_if_stuck(name, status, timeout=None):
    """A started daemon timer that, unless cancelled within ``timeout`` s (default
    :data:`TEARDOWN_TIMEOUT`), writes one line and every thread's stack to stderr and ends the
    process with ``status()``.

    For the teardown after a node has stopped: in the Jazzy wheels a node was seen to hang in
    ``rcl_node_fini`` at exit. That call releases the GIL, so this timer runs. The node's work
    is done by then, so its exit status stays what it was, and the line says what did not finish.
    """
    timeout = TEARDOWN_TIMEOUT if timeout is None else timeout

    def fire():
        code = status()
        print(f'{name}: the teardown did not finish in {timeout:g} s; exiting without it '
              f'(status {code}). Where it was:', file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stdout.flush()
        os._exit(code)

    timer = threading.Timer(timeout, fire)
    timer.daemon = True
    timer.start()
    return timer


class BackgroundSpin:
    """Spin a node in a thread (services, parameters) until :meth:`stop`.

    ``executor``: the executor to spin in (default: a SingleThreadedExecutor in the node's
    context); it is shut down by :meth:`stop`.
    """

    def __init__(self, node, executor=None):
        self.executor = SingleThreadedExecutor(context=node.context) if executor is None \
            else executor
        self.executor.add_node(node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def stop(self, timeout=2.0):
        """Stop spinning and join the thread."""
        self.executor.shutdown(timeout_sec=timeout)
        self.thread.join(timeout)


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
    collection traverses them again, and collects the youngest generation less often: a full
    collection over those objects would show in the planner's goal -> plan latency, and in
    sim_arm it blocks the control thread (same GIL). Memory is freed by reference counting as
    before; only cycles wait longer.
    """
    gc.collect()
    gc.freeze()
    _, t1, t2 = gc.get_threshold()
    gc.set_threshold(threshold0, t1, t2)
