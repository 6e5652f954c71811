"""Ruckig's time-optimal jerk-limited step from any state, as exact phase tables.

The ``ruckig`` package computes the synchronized minimum-time profile from (q, qd, qdd) to
(q, qd, qdd) for n joints (:class:`RuckigSolver`); this module turns its phase durations and
jerks into tables for :func:`~trajectory_planner.profiles.scurve._ppoly`: refined so the end
state is exact (:func:`_refine`), with the time after which a start outside the limits is
back inside (:func:`_recovery_time`) and the note that says so (:func:`outside_note`).
"""

import numpy as np

from ..errors import InfeasibleError, PlanningError
from .jerk_phases import boundary_states, integrate

__all__ = ['JUNCTION_RTOL', 'RuckigSolver', 'outside_note']

#: end-state error (relative to 1 + |q0| + |qf|, 1 + |vf|, 1 + |af|) below which Ruckig's profile
#: is taken as it is: what remains is a step of rounding size where the forward- and
#: backward-written phases meet (scurve._ppoly)
REFINE_RTOL = 1e-13
#: position gap (relative to max(1, |q|)) between the forward- and backward-written phases above
#: which the junction's jerk absorbs it (scurve._ppoly); the refinement goes to REFINE_RTOL
#: where that is well conditioned, so only long phases (a long cruise) get here
JUNCTION_RTOL = 1e-11
#: largest correction of a phase duration (relative to T) the refinement takes
STEP_MAX = 1e-3


class RuckigSolver:
    """Ruckig for n joints under fixed limits (one set of objects, reused across calls).

    ``duration(...)``: the synchronized minimum duration from state a to state b (inf where
    Ruckig finds none), the cheap call of a search; ``tables(...)``: that solution as phase
    tables (T, dur (n, 9), jerk (n, 9), inside (n,), inexact (n,)) for scurve's PPoly: Ruckig's
    two brake phases, then its seven profile phases, refined by :func:`_refine` so the end
    state is exact; ``inside``: s after the start from which the joint is within vmax and amax
    (0.0 unless its start state needs Ruckig's brake, see :func:`_recovery_time`); ``inexact``:
    joints whose phases do not end on the target state (:func:`_inexact`).
    """

    def __init__(self, n, vmax, amax, jmax):
        try:
            import ruckig  # install_requires; imported here so the rest works without it
        except ImportError:
            raise PlanningError('scurve: a moving start or target needs the ruckig package '
                                '(pip install ruckig)') from None
        self._errors = (ruckig.RuckigError, ValueError)
        self.n = n
        self._otg, self._inp, self._out = (ruckig.Ruckig(n), ruckig.InputParameter(n),
                                           ruckig.Trajectory(n))
        self._inp.synchronization = ruckig.Synchronization.Phase
        self.set_limits(vmax, amax, jmax)

    def set_limits(self, vmax, amax, jmax):
        """New per-joint limits (n,) for the next calls."""
        self.vmax, self.amax, self.jmax = vmax, amax, jmax
        inp = self._inp
        inp.max_velocity, inp.max_acceleration = vmax.tolist(), amax.tolist()
        inp.max_jerk = jmax.tolist()

    def _calculate(self, qa, va, aa, qb, vb, ab, min_duration):
        inp = self._inp
        inp.current_position, inp.current_velocity = qa.tolist(), va.tolist()
        inp.current_acceleration = aa.tolist()
        inp.target_position, inp.target_velocity = qb.tolist(), vb.tolist()
        inp.target_acceleration = ab.tolist()
        inp.minimum_duration = min_duration
        # the binding raises ValueError for result codes it cannot name: -101 is a duration
        # over Ruckig's bound of 7.6e3 s
        self._otg.calculate(inp, self._out)
        return self._out.duration

    def duration(self, qa, va, aa, qb, vb, ab, min_duration=None):
        """Synchronized minimum duration (s) from (qa, va, aa) to (qb, vb, ab), inf if none."""
        try:
            return self._calculate(qa, va, aa, qb, vb, ab, min_duration)
        except self._errors:
            return np.inf

    def limiting_joint(self):
        """The joint with the longest own minimum time in the last solved motion."""
        d = self._out.independent_min_durations
        return max(range(self.n), key=d.__getitem__)

    def tables(self, qa, va, aa, qb, vb, ab, min_duration=None, who='scurve_from_state'):
        """(T, dur, jerk, inside, inexact) of the motion from state a to b (see the class)."""
        try:
            T = float(self._calculate(qa, va, aa, qb, vb, ab, min_duration))
        except self._errors as exc:
            why = str(exc).strip()
            if isinstance(exc, ValueError) and '-101' in why:
                why = 'the motion would last longer than its bound of 7.6e3 s'
            raise InfeasibleError(f'{who}: no jerk-limited motion found from q = {qa.tolist()}, '
                                  f'qd = {va.tolist()}, qdd = {aa.tolist()} to q = '
                                  f'{qb.tolist()}, qd = {vb.tolist()}, qdd = {ab.tolist()} '
                                  f'(Ruckig: {why})') from None
        n = self.n
        dur = np.empty((n, 9))
        jerk = np.empty((n, 9))
        brake = np.empty(n)
        for i, prof in enumerate(self._out.profiles[0]):
            br = prof.brake
            if prof.accel.duration > 0:
                raise InfeasibleError(f'{who}: the target state is outside the limits')
            dur[i, :2], jerk[i, :2], brake[i] = br.t, br.j, br.duration
            dur[i, 2:], jerk[i, 2:] = prof.t, prof.j
        end = boundary_states((qa, va, aa), jerk, dur)[:, :, -1]
        scale = 1.0 + np.abs(np.stack([np.abs(qa) + np.abs(qb), vb, ab]))
        off = np.abs(end - np.stack([qb, vb, ab])) > REFINE_RTOL * scale
        for i in range(n):
            if off[:, i].any():
                _refine(dur[i], jerk[i], (qa[i], va[i], aa[i]), (qb[i], vb[i], ab[i]),
                        self.vmax[i], self.amax[i], T)
            if brake[i] > 0:
                brake[i] = _recovery_time(dur[i], jerk[i], va[i], aa[i], self.vmax[i],
                                          self.amax[i])
        return T, dur, jerk, brake, _inexact(dur, jerk, (qa, va, aa), (qb, vb, ab), self.jmax)


def _inexact(dur, jerk, start, end, jmax):
    """Joints (n,) whose phases, even refined, do not reach the end state closely enough.

    Ruckig accepts profiles up to ~1e-8 off in position. What the refinement could not remove
    is either a rounding step (below JUNCTION_RTOL of the position, 1e-10 in qd and qdd) or a
    position gap the longest phase h can absorb in its jerk (scurve._ppoly) with steps of
    3 gap / h in qd and 6 gap / h^2 in qdd below 1e-10 and 6 gap / h^3 below 1e-10 jmax; any
    other joint is inexact (seen on tiny moves, a 1e-12 move ending 1e-8 off) and needs
    another profile.
    """
    got = boundary_states(start, jerk, dur)[:, :, -1]
    gap = np.abs(got - np.stack(end))
    h = np.maximum(dur.max(axis=1), 1e-300)
    g = gap[0]
    pos_ok = (g <= JUNCTION_RTOL * np.maximum(1.0, np.abs(end[0]))) | (
        (3.0 * g / h <= 1e-10) & (6.0 * g / h ** 2 <= 1e-10) & (6.0 * g / h ** 3 <= 1e-10 * jmax))
    return ~(pos_ok & (gap[1] <= 1e-10) & (gap[2] <= 1e-10))


def _recovery_time(dur, jerk, v, a, vmax, amax):
    """Time (s from the start) after which |qd| <= vmax and |qdd| <= amax for good.

    Ruckig's brake pre-profile ends in a state from which the limits can be kept, not always
    inside them (a velocity over vmax with the acceleration already pulling it back): the
    crossing may come in the next phases. Per phase, qdd is linear and qd quadratic in the
    local time; the last sub-interval between their crossings of the limits that is outside
    ends the violation.
    """
    t = last = 0.0
    for h, j in zip(dur.tolist(), jerk.tolist()):
        if h > 0:
            cuts = [0.0, h]
            for c in (-amax, amax):
                if j != 0.0:
                    cuts.append((c - a) / j)
            for c in (-vmax, vmax):
                # v + a tau + j tau^2 / 2 = c
                if j != 0.0:
                    disc = a * a - 2.0 * j * (v - c)
                    if disc >= 0.0:
                        r = np.sqrt(disc)
                        cuts += [(-a + r) / j, (-a - r) / j]
                elif a != 0.0:
                    cuts.append((c - v) / a)
            cuts = sorted(x for x in cuts if 0.0 <= x <= h)
            for lo, hi in zip(cuts[:-1], cuts[1:]):
                m = 0.5 * (lo + hi)
                if abs(a + j * m) > amax or abs(v + m * (a + 0.5 * j * m)) > vmax:
                    last = t + hi
            v, a = v + h * (a + 0.5 * h * j), a + h * j
        t += h
    return last


def _refine(dur, jerk, start, end, vmax, amax, T, iterations=4):
    """Correct Ruckig's profile phase durations in place so that it ends on the target state.

    Ruckig accepts profiles whose end position is off by up to ~1e-8. Newton steps of least norm
    on the profile phases (not the brake) fix the end state (q, qd, qdd) while keeping the total
    duration, the jerks, and every plateau at a limit (an acceleration plateau at amax keeps its
    acceleration, a cruise at vmax its velocity), so no limit is exceeded by the correction.
    A step that would make a phase negative, moves a phase by more than STEP_MAX T, or does not
    shrink the error, is not taken (the phases of tiny moves make the system ill-conditioned):
    the profile then stays as it was.
    """
    K = dur.size
    var = [k for k in range(2, K) if dur[k] > 1e-12 * T]
    if not var:
        return
    scale = (1.0 + abs(end[0]) + abs(start[0]), 1.0 + abs(end[1]), 1.0 + abs(end[2]))
    last_err, last_dur = np.inf, dur.copy()
    for _ in range(iterations):
        # states at the phase boundaries
        S = [start]
        for k in range(K):
            S.append(integrate(*S[-1], jerk[k], dur[k]))
        res = [S[K][c] - end[c] for c in range(3)]
        err = max(abs(res[c]) / scale[c] for c in range(3))
        if err >= last_err:
            dur[:] = last_dur                   # the last step did not help: undo it
            return
        if err <= REFINE_RTOL:
            return
        last_err, last_dur = err, dur.copy()
        plateaus = []
        for k in range(2, K):
            if dur[k] > 0 and jerk[k] == 0.0:
                if abs(S[k][2]) >= amax * (1.0 - 1e-9):
                    plateaus.append((k, 2))
                elif abs(S[k][1]) >= vmax * (1.0 - 1e-9):
                    plateaus.append((k, 1))
        M = np.zeros((4 + len(plateaus), len(var)))
        for col, i in enumerate(var):
            # extending phase i by dt adds (qd, qdd, jerk_i) dt at its end; later phases carry it
            w = [S[i + 1][1], S[i + 1][2], jerk[i]]
            at = {i + 1: tuple(w)}
            for k in range(i + 1, K):
                h = dur[k]
                w = [w[0] + h * (w[1] + 0.5 * h * w[2]), w[1] + h * w[2], w[2]]
                at[k + 1] = tuple(w)
            M[0:3, col] = at[K]
            M[3, col] = 1.0
            for row, (k, c) in enumerate(plateaus):
                if k > i:
                    M[4 + row, col] = at[k][c]
        rhs = np.zeros(M.shape[0])
        rhs[:3] = [-r for r in res]
        delta = np.linalg.lstsq(M, rhs, rcond=None)[0]
        new = dur[var] + delta
        if np.any(new < 0.0) or np.abs(delta).max() > STEP_MAX * T:
            return                 # not a small correction: the system is ill-conditioned
        dur[var] = new


#: s: a brake shorter than this is a start state outside the limits by rounding only (a plan's
#: own setpoint at amax evaluated as amax (1 + 1e-16)); it is still planned, but not reported
BRAKE_NOTE_MIN = 1e-9


def outside_note(v0, a0, vmax, amax, brake, names):
    """Text naming the joints whose start state is outside the limits (or overshoots) by more
    than rounding (a brake of at least :data:`BRAKE_NOTE_MIN`)."""
    parts = []
    for i in np.nonzero(brake >= BRAKE_NOTE_MIN)[0]:
        what = []
        if abs(v0[i]) > vmax[i]:
            what.append(f'|v0| {abs(v0[i]):.6g} over vmax {vmax[i]:.6g}')
        if abs(a0[i]) > amax[i]:
            what.append(f'|a0| {abs(a0[i]):.6g} over amax {amax[i]:.6g}')
        if not what:
            what.append(f'a0 {a0[i]:.6g} too large to keep |qd| <= vmax {vmax[i]:.6g}')
        parts.append(f'{names[i]}: {", ".join(what)}')
    if not parts:
        return ''
    return (f'start state outside the limits ({"; ".join(parts)}): brought back inside in '
            f'{brake.max():.6g} s at the jerk and acceleration limits (Ruckig\'s brake)')
