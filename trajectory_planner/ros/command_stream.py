"""A periodic callback in a thread of its own: the planner's ``joint_command`` stream.

The planner's executor thread deserializes inputs, plans and answers ``~/plan``; a timer in that
executor waits for all of it. :class:`CommandStream` calls ``tick()`` at ``rate`` Hz from its own
thread instead, on absolute ``time.perf_counter`` deadlines, so a setpoint waits at most for the
GIL (the interpreter hands it over every ``sys.getswitchinterval()`` s; the planner sets
:data:`SWITCH_INTERVAL`), not for a callback to finish. :meth:`kick` calls it at once and
restarts the period from there (a new plan's first setpoint goes out when it is accepted).
``priority`` > 0 puts the thread under SCHED_FIFO at that priority (Linux, needs the
privilege): on a loaded machine the scheduler then runs it as soon as its deadline comes.
"""

import os
import threading
import time

SWITCH_INTERVAL = 1e-3   # s, sys.setswitchinterval in a process with a command stream


class CommandStream:
    """Calls ``tick()`` every ``1/rate`` s in a daemon thread until :meth:`stop`.

    ``on_error(exc)`` gets an exception raised by ``tick`` (the stream goes on); after
    :meth:`stop` or while ``alive()`` is false the thread ends instead. ``note(text)`` gets one
    line on the ``priority`` (applied or why not).
    """

    def __init__(self, tick, rate, on_error, alive=lambda: True, name='command_stream',
                 priority=0, note=None):
        self._tick = tick
        self._priority = int(priority)
        self._note = note
        self._on_error = on_error
        self._alive = alive
        self.period = 1.0 / float(rate)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def set_rate(self, rate):
        """Tick at ``rate`` Hz from now on (the next tick comes at once)."""
        self.period = 1.0 / float(rate)
        self._wake.set()

    def kick(self):
        """Tick now (from the stream's thread) and count the period from there."""
        self._wake.set()

    def stop(self, timeout=2.0):
        """End the thread and join it (bounded by ``timeout`` s)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def _set_priority(self):
        if self._priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self._priority))
            text = f'joint_command thread at SCHED_FIFO priority {self._priority}'
        except (AttributeError, OSError) as exc:
            text = f'realtime_priority {self._priority} not applied: {exc}'
        if self._note is not None:
            self._note(text)

    def _run(self):
        self._set_priority()
        perf = time.perf_counter
        deadline = perf() + self.period
        while not self._stop.is_set():
            kicked = self._wake.wait(max(deadline - perf(), 0.0))
            if self._stop.is_set():
                return
            if kicked:
                self._wake.clear()
            start = perf()
            try:
                self._tick()
            except Exception as exc:  # noqa: BLE001 - reported; a context shut down ends it
                if self._stop.is_set() or not self._alive():
                    return
                self._on_error(exc)
            # a tick later than one period (a stall) resyncs instead of bursting to catch up
            deadline = start + self.period if kicked or start - deadline > self.period \
                else deadline + self.period
