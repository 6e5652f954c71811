"""When the planner's plans start and how its ``joint_command`` stream joins them (execution:
stream): :class:`StreamTiming`, a mixin of :class:`~trajectory_planner.ros.planner.PlannerNode`.

The stream runs in a thread of its own (:mod:`.command_stream`) while the executor thread
plans. A new plan starts from the running plan's state at its start time t, and the stream
must not run past t on the old plan meanwhile: consecutive setpoints of the two plans would
differ by up to amax times the overrun. So:

- goals and cancels start now, and the stream holds (sends nothing stamped after t) until the
  plan is installed or the request is refused: a few ms;
- ``waypoints``, ``ee_path`` and ``ee_goal`` start STREAM_LEAD_MARGIN times the planning time
  per point their kind recently took (refusals included, at most STREAM_LEAD_MAX s) after they
  arrive, and the old plan is streamed on until then (a large request does not stall the
  stream; one that takes longer than its lead holds from its start time on);
- a request that arrives while the arm holds the end of a plan (at rest) holds nothing: its plan
  from that rest state is moved to start where the stream is when it is installed (exact: the
  state before it is constant).

It uses the node's ``_traj``, ``_now``, ``moving``, ``execution``, ``_stream``, ``_pub_cmd``,
``_cmd_cdr`` and ``_stamp_ns``.
"""

import functools
import threading
import time

import numpy as np

STREAM_LEAD_KINDS = ('waypoints', 'ee_path', 'ee_goal')
STREAM_LEAD_MARGIN = 1.5    # times the recent planning time per point
STREAM_LEAD_MAX = 1.0       # s
STREAM_COST_DECAY = 0.9     # the estimate falls by this factor per request when planning is faster


def releasing(handler):
    """A request handler: the stream hold it may start (:meth:`StreamTiming._stream_start`)
    ends with it, whether it planned, refused or returned early."""
    @functools.wraps(handler)
    def wrapped(self, *args):
        try:
            return handler(self, *args)
        finally:
            self._release()
    return wrapped


def _from_rest(traj):
    """True when ``traj`` starts with qd = 0 on every joint (its qdd may step there, as a
    trapezoid's does: shifted or not, the step is the same)."""
    return not np.any(traj.state(traj.t0)[1])


class StreamTiming:
    """Start times of new plans, the hold of the stream while one is made, and the stream's
    tick."""

    def _init_stream_timing(self):
        self._hold = None            # plan time after which the stream sends nothing (or None)
        self._cmd_lock = threading.Lock()    # orders the hold, the install and the tick
        self._prev = None            # the plan before _traj, streamed until _traj.t0 (lead)
        self._last_cmd = None        # plan time of the last setpoint streamed
        self._planning = None        # (what, points, perf_counter at start) of the request
        self._cost = {}              # what -> s of planning per point (recent maximum)

    def setpoint(self, t):
        """(q, qd, qdd) of the active plan at t, or None before the first plan."""
        traj = self._traj            # one read: the stream's thread calls this too
        if traj is not None and t < traj.t0 and self._prev is not None:
            traj = self._prev        # a plan that starts later (a lead): its predecessor
        return None if traj is None else traj.state(t)

    def _stream_start(self, points, what):
        """Plan time at which the plan of a request of kind ``what`` and size ``points``
        starts (see the module's description); starts the hold."""
        lead = 0.0
        if what in STREAM_LEAD_KINDS and points:
            lead = min(STREAM_LEAD_MAX,
                       STREAM_LEAD_MARGIN * self._cost.get(what, 0.0) * points)
        self._planning = (what, points, time.perf_counter())
        with self._cmd_lock:
            t = self._now()
            if self.moving(t):
                t += lead
                self._hold = t
        return t

    def _release(self):
        """End a hold without a new plan: the old one goes on (after :meth:`_install` there is
        nothing to end), and learn how long planning took per point, refusals included."""
        planning, self._planning = self._planning, None
        if planning is not None and planning[1]:
            what, points, t0 = planning
            self._cost[what] = max((time.perf_counter() - t0) / points,
                                   STREAM_COST_DECAY * self._cost.get(what, 0.0))
        self._hold = None

    def _install(self, traj):
        """Make ``traj`` the active plan (ending the hold); returns it, moved in time when it
        starts from a rest state the stream has held past its start."""
        with self._cmd_lock:
            last = self._last_cmd
            if (self.execution == 'stream' and last is not None and last > traj.t0
                    and not self.moving(traj.t0) and _from_rest(traj)):
                traj = traj.shifted(last - traj.t0)
            cur = self._traj
            # streamed until traj starts: the running plan, or (when that one has not started
            # yet, a lead) the one before it
            if cur is None or self._prev is None or traj.t0 >= cur.t0:
                self._prev = cur
            self._traj, self._hold = traj, None
        return traj

    def _on_command(self):
        """The stream's tick (its own thread): the active plan's setpoint now, unless held."""
        with self._cmd_lock:
            t = self._now()
            hold = self._hold
            if hold is not None and t > hold:
                return            # a plan from the state at `hold` is on its way
            sp = self.setpoint(t)
            if sp is not None:
                self._last_cmd = t
        if sp is None:
            return
        # stamped with the time the setpoint was evaluated at (the plan's clock)
        self._pub_cmd.publish(self._cmd_cdr.encode(*sp, stamp=self._stamp_ns(t)))
