"""The fault suite (``make faults``): faults injected into a live graph, one graph per case.

Each case starts planner, sim_arm, kinematics and recorder (lab_3dof; the recorder writes to a
temporary bag), sets a motion going, injects its fault mid-motion and then checks what the issue
asks of it: the arm at rest or on its plan, within its limits, nothing recorded lost. Per case it
prints what happened, the arm's peak |qd|/vmax and |qdd|/amax after the fault (finite
differences of joint_states: a jump shows far above 1), the largest distance a joint moved after
the fault, joint_states received by this client against those in the bag (and the stamps missing
from sim_arm's 10 ms sequence there), the recorder's own lost count and the nodes' exit codes.
Exit status 0 when every case passes, 1 otherwise.

    python faults/run.py [--case NAME ...] [--preempt-seconds 60] [--demos 10]

Cases: planner_kill, planner_stop, sim_arm_stop, sim_arm_restart, sim_arm_reset, kinematics_kill,
recorder_kill, recorder_stop, disk_full (a 2 MB tmpfs; skipped without the privilege to mount),
spoofed_joint_states, preempt (goals at 20 Hz), shutdown (SIGINT: every node exits 0, the bag is
complete), circle_demos (``--demos`` consecutive ``demo --scenario circle`` runs exit 0 with no
traceback in any log). ``--case soak`` (``make soak``, not in the default set): a goal every 50 ms
for ``--soak-minutes``, every node's RSS sampled.
"""

import argparse
import contextlib
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from trajectory_planner.bag_reader import rosbag2_metadata
from trajectory_planner.kinematics import load_robot
from trajectory_planner.ros.graph import Client, Graph, private_env

ROBOT = load_robot('lab_3dof')
NAMES = list(ROBOT.joint_names)
VMAX = np.asarray(ROBOT.limits.velocity, dtype=float)
AMAX = np.asarray(ROBOT.limits.acceleration, dtype=float)
HOME = [0.0, 0.0, 0.0]
FAR = [-2.5, 2.0, -2.0]
PUBLISH_PERIOD = 0.01            # s, sim_arm's joint_states (config/params.yaml)
WAIT = 30.0
# finite differences of an arm kept within its limits, over stamps rounded to the nanosecond
PEAK_TOL = 1e-5


def _realtime_priority():
    """SCHED_FIFO priority for sim_arm's control thread where this user may set one (root or
    an RLIMIT_RTPRIO), as ros2_control's controller manager runs at 50; else 0 (normal). The
    graph under 20 goals/s needs about all of 2 cores: at normal priority the 1 kHz loop fell
    over a second behind and resynced, and 200-900 joint_states stamps were never published."""
    import resource
    soft = resource.getrlimit(resource.RLIMIT_RTPRIO)[0]
    if os.geteuid() == 0 or soft == resource.RLIM_INFINITY or soft >= 50:
        return 50
    return 0


def _sec(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


class Case:
    """One graph for one fault: start, figures, stop."""

    def __init__(self, tmp, name, execution='action', nodes=('planner', 'sim_arm', 'kinematics'),
                 bag=None, recorder_params=None):
        self.name = name
        self.dir = pathlib.Path(tmp) / name
        self.bag = bag or self.dir / 'bag'
        self.env = private_env()
        os.environ.update({k: self.env[k] for k in ('ROS_DOMAIN_ID',
                                                    'ROS_AUTOMATIC_DISCOVERY_RANGE')})
        params = {'planner': {'execution': execution},
                  'sim_arm': {'realtime_priority': _realtime_priority()},
                  'recorder': dict({'output': str(self.bag)}, **(recorder_params or {}))}
        self.graph = Graph(list(nodes) + ['recorder'], env=self.env, log_dir=self.dir / 'logs',
                           params=params)
        self.extra = []                  # graphs started later (a restarted sim_arm)
        self.codes = {}
        self.notes = []
        self.ok = True
        self.reported = False
        self.client = None
        self.ctx = None
        self.own_stamps = set()          # joint_states this client published (spoofs)

    def start(self):
        import rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.graph.start()
        self.client = Client(name=f'faults_{self.name}', context=self.ctx)
        if not self.client.wait_ready(timeout=120.0):
            raise RuntimeError(f'{self.name}: graph not ready; dead {self.graph.dead()}')
        # the recorder has subscribed joint_states once the publisher sees two readers
        self.client.wait(lambda: self.client.goal_pub.get_subscription_count() >= 2, WAIT)
        self.client.spin(0.5)
        return self

    def check(self, cond, text):
        if not cond:
            self.ok = False
            self.notes.append(f'FAILED: {text}')
            if self.reported:   # a check after the report's lines: say so there
                print(f'[FAIL] {self.name}: {text}', flush=True)
        return cond

    def go(self, q, wait=True):
        plan, why, _ = self.client.send_goal(NAMES, q, timeout=WAIT)
        if not self.check(plan is not None, f'goal {q} not planned: {why}'):
            return None
        if wait:
            end = _sec(plan.points[-1].time_from_start) + WAIT
            self.check(self.client.wait_settled(q, NAMES, end, tol=2e-3, vel_tol=2e-2),
                       f'the arm did not settle at {q}')
        return plan

    def far_motion(self):
        """From HOME, a goal to FAR; returns the time 40 % into that motion (the fault's)."""
        self.go(HOME)
        plan = self.go(FAR, wait=False)
        return self.mid_motion(plan) if plan is not None else self.client.now()

    def mid_motion(self, plan, fraction=0.4):
        t0 = _sec(plan.header.stamp)
        dur = _sec(plan.points[-1].time_from_start)
        self.client.wait(lambda: self.client.now() > t0 + fraction * dur, WAIT)
        return self.client.now()

    def settle(self, seconds=1.0):
        t_end = self.client.now() + seconds
        self.client.wait(lambda: self.client.now() > t_end, seconds + WAIT)

    def stop(self):
        if self.client is not None:
            self.client.close()
        import rclpy
        rclpy.try_shutdown(context=self.ctx)
        for g in self.extra:
            self.codes.update(g.stop(timeout=5.0))
        codes = self.graph.stop(timeout=5.0, order=['planner', 'sim_arm', 'kinematics',
                                                    'recorder'])
        self.codes = {**codes, **self.codes}
        return self.codes

    # -- figures ------------------------------------------------------------------------------
    def motion_after(self, t_fault):
        """(peak |qd|/vmax, peak |qdd|/amax, largest distance moved) on joint_states after
        ``t_fault`` (s, ROS time)."""
        msgs = [m for m in self.client.msgs['joint_states'] if _sec(m.header.stamp) >= t_fault
                and _sec(m.header.stamp) not in self.own_stamps]
        if len(msgs) < 3:
            return float('nan'), float('nan'), float('nan')
        t = np.array([_sec(m.header.stamp) for m in msgs])
        order = np.argsort(t, kind='stable')
        t = t[order]
        q = np.array([m.position for m in msgs])[order]
        qd = np.array([m.velocity for m in msgs])[order]
        dt = np.diff(t)
        keep = dt > 0
        qdd = np.abs(np.diff(qd, axis=0))[keep] / dt[keep, None]
        rv = float(np.max(np.abs(qd) / VMAX))
        ra = float(np.max(qdd / AMAX)) if qdd.size else 0.0
        moved = float(np.max(np.sum(np.abs(np.diff(q, axis=0)), axis=0)))
        return rv, ra, moved

    def bag_figures(self):
        """(joint_states in the bag, stamps missing from the 10 ms sequence, recorder lost,
        bag complete) — the bag as the recorder left it (recovered when truncated)."""
        from trajectory_planner.bag_reader import bag_info, read_messages
        from trajectory_planner.cdr import header_stamp
        try:
            info = bag_info(str(self.bag))
        except Exception as exc:  # noqa: BLE001 - reported as a figure of the case
            return 0, -1, None, f'unreadable: {exc}'
        stamps = np.unique([header_stamp(m.data) for m in
                            read_messages(str(self.bag), ['/joint_states'])])
        missing = int(round((stamps[-1] - stamps[0]) / PUBLISH_PERIOD)) + 1 - stamps.size \
            if stamps.size else -1
        if missing > 0:
            gaps = np.diff(stamps)
            big = gaps > 1.5 * PUBLISH_PERIOD
            self.notes.append(f'joint_states gaps in the bag: {int(big.sum())}, the longest '
                              f'{gaps.max():.3f} s at t = {stamps[int(np.argmax(gaps))]:.3f}')
        rec = info['recorder'] or {}
        return stamps.size, missing, rec.get('lost'), info['complete']

    def report(self, what, t_fault, expect_codes=None, gaps_ok=False):
        """Stop the graph, check and print the case's figures. ``expect_codes``: the exit codes
        that are the fault's own ({node: code}; every other node must exit 0); ``gaps_ok``: the
        fault stops joint_states or the recording itself (a restart, a killed or full
        recorder), so stamps missing from the bag are expected."""
        rv, ra, moved = self.motion_after(t_fault)
        received = len(self.client.msgs['joint_states'])
        codes = self.stop()
        n_bag, missing, lost, complete = self.bag_figures()
        expect = dict({n: 0 for n in codes}, **(expect_codes or {}))
        bad = {n: c for n, c in codes.items() if c != expect[n]}
        self.check(not bad, f'exit codes {bad}, expected {expect}')
        for n in bad:
            # a node killed after ignoring SIGINT and SIGTERM wrote its threads' stacks first
            # (SIGUSR1, runtime.run_node): where it hung; the case's directory is temporary
            graph = next((g for g in [self.graph, *self.extra] if n in g.procs), None)
            tail = graph.log_tail(n, 60) if graph is not None else ''
            self.notes.append(f'the end of {n}\'s log:\n' + '\n'.join(
                f'      | {line}' for line in tail.splitlines()))
        if not gaps_ok:
            self.check(missing == 0 and not lost, f'the bag lost joint_states: {missing} stamps '
                                                  f'missing, recorder lost {lost}')
        self.check(not rv > 1 + PEAK_TOL and not ra > 1 + PEAK_TOL,     # nan: no samples
                   f'after the fault the arm exceeded its limits: |qd|/vmax {rv:.6f}, '
                   f'|qdd|/amax {ra:.6f}')
        verdict = 'PASS' if self.ok else 'FAIL'
        print(f'[{verdict}] {self.name}: {what}', flush=True)
        print(f'    after the fault: peak |qd|/vmax {rv:.6f}, |qdd|/amax {ra:.6f}, a joint moved '
              f'at most {moved:.4f} rad', flush=True)
        print(f'    joint_states: {received} received here (best effort), {n_bag} in the bag, '
              f'{missing} stamps missing there; recorder lost {lost}; bag complete {complete}',
              flush=True)
        print(f'    exit codes: {codes}', flush=True)
        for note in self.notes:
            print(f'    {note}', flush=True)
        self.reported = True
        return self.ok


# -- the cases ----------------------------------------------------------------------------------
def planner_kill(tmp, args):
    c = Case(tmp, 'planner_kill').start()
    t_f = c.far_motion()
    c.graph.signal('planner', signal.SIGKILL)
    c.check(c.client.wait_settled(FAR, NAMES, WAIT, tol=2e-3, vel_tol=2e-2),
            'the arm did not complete the trajectory it was given')
    c.settle(0.5)
    return c.report('kill -9 of the planner mid-motion: the controller finishes the trajectory',
                    t_f, expect_codes={'planner': -signal.SIGKILL})


def _stop_and_continue(tmp, node, what):
    c = Case(tmp, f'{node}_stop').start()
    t_f = c.far_motion()
    c.graph.signal(node, signal.SIGSTOP)
    time.sleep(0.3)
    c.graph.signal(node, signal.SIGCONT)
    c.check(c.client.wait_settled(FAR, NAMES, WAIT, tol=2e-3, vel_tol=2e-2),
            'the arm did not reach the goal after the stall')
    c.settle(0.5)
    return c.report(what, t_f)


def planner_stop(tmp, args):
    return _stop_and_continue(tmp, 'planner', 'SIGSTOP of the planner for 300 ms mid-motion')


def sim_arm_stop(tmp, args):
    return _stop_and_continue(tmp, 'sim_arm', 'SIGSTOP of sim_arm for 300 ms mid-motion: it '
                                              'catches up within its limits')


def _restarted(c, t_f, what):
    """After a restart/reset mid-plan: a WARN from the planner, the arm holds q = 0, and a new
    goal is planned from there. The figures start at the first joint_states at q = 0 (the
    restart itself sets the arm there at rest: that step is sim_arm's, not a motion)."""
    def at_zero():
        return next((_sec(m.header.stamp) for m in reversed(c.client.msgs['joint_states'])
                     if _sec(m.header.stamp) > t_f and np.abs(m.position).max() < 0.05), None)
    t_zero = c.client.wait(at_zero, WAIT)
    c.check(t_zero is not None, 'no joint_states at q = 0 after the restart')

    def warned():
        return any('restarted or reset' in st.message and st.level == st.WARN
                   for _, st in c.client.statuses(0, 'joint_states'))
    c.check(c.client.wait(warned, WAIT), 'no WARN from the planner about the restart')
    c.settle(1.0)
    q = np.array(c.client.message('joint_states', -1).position)
    c.check(np.abs(q).max() < 0.02, f'the arm did not hold where it was reset to: q = {q}')
    plan = c.go([0.4, 0.3, -0.3])
    if plan is not None:
        c.check(np.abs(np.array(plan.points[0].positions)).max() < 0.02,
                f'the next plan starts at {list(plan.points[0].positions)}, not at q = 0')
    return c.report(what, t_zero if t_zero is not None else t_f, gaps_ok=True)


def sim_arm_restart(tmp, args):
    c = Case(tmp, 'sim_arm_restart').start()
    t_f = c.far_motion()
    c.graph.signal('sim_arm', signal.SIGKILL)
    fresh = Graph(['sim_arm'], env=c.env, log_dir=c.dir / 'logs_restart')
    c.extra.append(fresh.start())
    return _restarted(c, t_f, 'kill -9 of sim_arm mid-motion and a fresh sim_arm (at q = 0)')


def sim_arm_reset(tmp, args):
    c = Case(tmp, 'sim_arm_reset').start()
    t_f = c.far_motion()
    res = c.client.call_trigger('sim_arm/reset', timeout=WAIT)
    c.check(res is not None and res.success, 'sim_arm/reset failed')
    return _restarted(c, t_f, 'sim_arm ~/reset mid-plan')


def kinematics_kill(tmp, args):
    c = Case(tmp, 'kinematics_kill').start()
    t_f = c.far_motion()
    c.graph.signal('kinematics', signal.SIGKILL)
    c.check(c.client.wait_settled(FAR, NAMES, WAIT, tol=2e-3, vel_tol=2e-2),
            'the motion did not complete without the kinematics node')
    c.go(HOME)
    return c.report('kill -9 of the kinematics node mid-motion: planning and control go on', t_f,
                    expect_codes={'kinematics': -signal.SIGKILL})


def _flushed(bag_dir, topic):
    """Messages of ``topic`` the bag's ``metadata.yaml`` counts: what the file held at the
    recorder's last flush (it rewrites the file at every flush), 0 before the first."""
    info = rosbag2_metadata(bag_dir) or {}
    return sum(t['message_count'] for t in info.get('topics_with_message_count', [])
               if t['topic_metadata']['name'] == topic)


def recorder_kill(tmp, args):
    from trajectory_planner.bag import recover
    c = Case(tmp, 'recorder_kill').start()
    # the case is about what a flush wrote: kill once one has written joint_states (on a
    # loaded machine the first flush can come after the motion's 40 % point, and the
    # killed bag then held nothing to keep)
    flushed = c.client.wait(lambda: _flushed(c.bag, '/joint_states') > 0, WAIT)
    t_f = c.far_motion()
    c.graph.signal('recorder', signal.SIGKILL)
    c.go(HOME)
    ok = c.report('kill -9 of the recorder mid-motion: the bag keeps what was written', t_f,
                  expect_codes={'recorder': -signal.SIGKILL}, gaps_ok=True)
    ok = c.check(flushed, f'no flush wrote joint_states within {WAIT:g} s') and ok
    # metadata.yaml is written at the start and at every flush: the killed bag's directory
    # still has one, so rosbag2 tools and rosbags find its storage file
    meta = c.bag / 'metadata.yaml'
    ok = c.check(meta.exists(), 'the killed bag has no metadata.yaml') and ok
    try:
        from rosbags.highlevel import AnyReader
        with AnyReader([c.bag]) as reader:
            n = sum(1 for _ in reader.messages())
        print(f'    rosbags reads the killed bag as it is: {n} messages', flush=True)
    except Exception as exc:  # noqa: BLE001 - reported; recovery below is the remedy
        print(f'    rosbags does not read the killed bag as it is ({type(exc).__name__}: '
              f'{str(exc)[:100]}); info --recover rewrites it', flush=True)
    fixed = c.dir / 'recovered.mcap'
    try:
        info = recover(str(c.bag), str(fixed))
        counts = {t['name']: t['count'] for t in info['topics']}
        print(f'    recovered: complete {info["complete"]}, {counts.get("/joint_states", 0)} '
              f'joint_states', flush=True)
        ok = c.check(info['complete'] and counts.get('/joint_states', 0) > 0,
                     'the recovered bag is empty or incomplete') and ok
    except Exception as exc:  # noqa: BLE001 - a failed recovery is the case's failure
        ok = c.check(False, f'recover failed: {exc}')
    return ok


def recorder_stop(tmp, args):
    return _stop_and_continue(tmp, 'recorder', 'SIGSTOP of the recorder for 300 ms mid-motion: '
                                               'nothing lost once it runs again')


def disk_full(tmp, args):
    mnt = pathlib.Path(tmp) / 'small_fs'
    mnt.mkdir()
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=2m', 'tmpfs', str(mnt)],
                      capture_output=True).returncode != 0:
        print('[SKIP] disk_full: cannot mount a tmpfs here (needs root)', flush=True)
        return True
    try:
        c = Case(tmp, 'disk_full', bag=mnt / 'bag', recorder_params={'min_free_mb': 0.5,
                                                                     'flush_interval': 0.2,
                                                                     'compression': 'none'})
        c.start()
        t_f = c.client.now()
        deadline = time.monotonic() + 60.0
        k = 0
        while c.graph.procs['recorder'].poll() is None and time.monotonic() < deadline:
            c.go(FAR if k % 2 else HOME, wait=False)
            c.client.spin(0.3)
            k += 1
        code = c.graph.procs['recorder'].poll()
        c.check(code == 3, f'recorder exit code {code}, expected 3 (disk full)')
        errors = [st.message for arr in c.client.msgs['diagnostics'] for st in arr.status
                  if st.name.startswith('recorder') and st.level == st.ERROR]
        c.check(bool(errors), 'no ERROR from the recorder on /diagnostics')
        if errors:
            c.notes.append(f'recorder said: {errors[0][:160]}')
        c.go(HOME)
        return c.report('the recorder writes into a 2 MB file system until it is full', t_f,
                        expect_codes={'recorder': 3}, gaps_ok=True)
    finally:
        subprocess.run(['umount', '-l', str(mnt)], capture_output=True)


def spoofed_joint_states(tmp, args):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    c = Case(tmp, 'spoofed_joint_states', execution='stream').start()
    home = np.array([0.3, -0.2, 0.4])
    c.go(home)
    pub = c.client.node.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    c.client.wait(lambda: pub.get_subscription_count() >= 1, WAIT)     # the planner's
    c.client.spin(0.5)
    t_f = c.client.now()
    for q, qd in ((home + [1.0, 0, 0], None), (home + [10.0, 0, 0], None),
                  (home, [0.0, 1e300, 0.0])):
        msg = JointState(name=NAMES, position=[float(x) for x in q],
                         velocity=[float(x) for x in (qd or [0.0] * 3)])
        msg.header.stamp = c.client.node.get_clock().now().to_msg()
        c.own_stamps.add(_sec(msg.header.stamp))
        pub.publish(msg)
        c.client.spin(0.05)
    refused = [st.message for _, st in c.client.statuses(0, 'joint_states')
               if st.message.startswith('rejected')]
    c.check(len(refused) >= 3, f'{len(refused)} of 3 spoofed samples refused')
    plan = c.go([0.5, 0.0, 0.2])
    if plan is not None:
        c.check(np.abs(np.array(plan.points[0].positions) - home).max() < 2e-3,
                f'the next plan starts at {list(plan.points[0].positions)}, not where the arm is')
    for text in refused[:3]:
        c.notes.append(f'planner said: {text[:150]}')
    return c.report('spoofed joint_states (a 1 rad jump, 10 rad, qd = 1e300) just before a goal',
                    t_f)


def preempt(tmp, args):
    c = Case(tmp, 'preempt').start()
    c.go(HOME)
    t_f = c.client.now()
    p0 = len(c.client.msgs['planned_trajectory'])
    end = time.monotonic() + args.preempt_seconds
    k = 0
    while time.monotonic() < end:
        msg = c.client.JointState(name=NAMES, position=[float(x) for x in
                                                        (FAR if k % 2 else [0.3, -0.2, 0.4])])
        c.client.goal_pub.publish(msg)
        k += 1
        c.client.spin(0.05)
    c.client.spin(1.0)
    plans = len(c.client.msgs['planned_trajectory']) - p0
    c.go(HOME)
    t_last = c.client.now()
    ok = c.report(f'{k} goals at 20 Hz for {args.preempt_seconds:g} s, each replacing the '
                  f'running motion', t_f)
    from trajectory_planner.bag_reader import read_messages
    from trajectory_planner.cdr import header_stamp
    in_bag = sum(1 for m in read_messages(str(c.bag), ['/planned_trajectory'])
                 if t_f <= header_stamp(m.data) <= t_last)
    print(f'    planned_trajectory: {plans} received here (reliable), {in_bag} in the bag over '
          f'the window (with the final goal home)', flush=True)
    return c.check(in_bag >= plans, f'the bag holds {in_bag} of {plans} plans') and ok


def shutdown(tmp, args):
    c = Case(tmp, 'shutdown').start()
    t_f = c.far_motion()
    c.client.spin(0.3)
    ok = c.report('SIGINT to every node mid-motion', t_f)
    _, _, _, complete = c.bag_figures()
    return c.check(complete is True, f'bag complete: {complete}') and ok


def _rss_mb(pid):
    try:
        for line in pathlib.Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def soak(tmp, args):
    """``make soak``: a new goal every 50 ms for ``--soak-minutes``; every node's RSS sampled
    every 10 s; growth after the first minute (warm-up) under 5 %, nothing lost in the bag, the
    arm within its limits throughout."""
    c = Case(tmp, 'soak').start()
    c.go(HOME)
    t_f = c.client.now()
    rng = np.random.default_rng(7)
    lim = np.asarray(ROBOT.limits.position, dtype=float)
    rss = {name: [] for name in c.graph.procs}
    seen = []
    t_end = time.monotonic() + 60.0 * args.soak_minutes
    next_sample = time.monotonic()
    k = 0
    while time.monotonic() < t_end:
        q = rng.uniform(0.8 * lim[:, 0], 0.8 * lim[:, 1])
        c.client.goal_pub.publish(c.client.JointState(name=NAMES, position=q.tolist()))
        k += 1
        c.client.spin(0.05)
        if time.monotonic() >= next_sample:
            for name, p in c.graph.procs.items():
                rss[name].append(_rss_mb(p.pid))
            next_sample += 10.0
            # keep this client's memory flat: only the newest messages are needed (and the
            # stamps of joint_states, to tell a stalled sim_arm from a recorder that missed some)
            seen.extend(_sec(m.header.stamp) for m in c.client.msgs['joint_states'][:-2000])
            for key in ('joint_states', 'joint_command', 'planned_trajectory', 'diagnostics'):
                del c.client.msgs[key][:-2000]
    c.go(HOME)
    seen = np.unique(seen + [_sec(m.header.stamp) for m in c.client.msgs['joint_states']])
    gaps = np.diff(seen)
    if gaps.size and gaps.max() > 0.1:
        k_max = int(np.argmax(gaps))
        c.notes.append(f'joint_states as this client received them: {int((gaps > 0.1).sum())} '
                       f'gaps over 0.1 s, the longest {gaps.max():.3f} s at t = {seen[k_max]:.3f} '
                       f'(best effort: a gap here and in the bag is sim_arm\'s)')
    for name, values in rss.items():
        warm = [v for v in values[6:] if np.isfinite(v)]          # after the first minute
        g = (warm[-1] / warm[0] - 1.0) if len(warm) >= 2 else float('nan')
        c.notes.insert(0, f'{name}: RSS {warm[0] if warm else float("nan"):.1f} -> '
                          f'{values[-1]:.1f} MB after warm-up, growth {100 * g:+.2f} % '
                          f'(each minute: {" ".join(f"{v:.0f}" for v in values[::6])})')
        c.check(not g > 0.05, f'{name} grew {100 * g:.2f} % (limit 5 %)')
    return c.report(f'{k} goals, one every 50 ms, for {args.soak_minutes:g} min', t_f)


def circle_demos(tmp, args):
    failures = []
    t_all = time.monotonic()
    for i in range(args.demos):
        runs = pathlib.Path(tmp) / f'circle_{i}'
        env = dict(os.environ)
        env.pop('ROS_DOMAIN_ID', None)
        res = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'demo',
                              '--scenario', 'circle', '--runs-dir', str(runs),
                              '--startup-timeout', '120'], env=env, capture_output=True,
                             text=True, timeout=600)
        logs = ''.join(p.read_text(errors='replace') for p in runs.rglob('*.log'))
        text = res.stdout + res.stderr + logs
        if res.returncode != 0 or 'Traceback' in text:
            failures.append((i, res.returncode, (res.stderr or res.stdout)[-300:]))
    ok = not failures
    print(f'[{"PASS" if ok else "FAIL"}] circle_demos: {args.demos - len(failures)} of '
          f'{args.demos} consecutive `demo --scenario circle` runs exited 0 with no traceback '
          f'in any output or log ({time.monotonic() - t_all:.0f} s)', flush=True)
    for i, code, tail in failures:
        print(f'    run {i}: exit {code}: {tail}', flush=True)
    return ok


CASES = {f.__name__: f for f in (planner_kill, planner_stop, sim_arm_stop, sim_arm_restart,
                                 sim_arm_reset, kinematics_kill, recorder_kill, recorder_stop,
                                 disk_full, spoofed_joint_states, preempt, shutdown,
                                 circle_demos, soak)}
DEFAULT = [name for name in CASES if name != 'soak']


@contextlib.contextmanager
def _kept(path):
    pathlib.Path(path).mkdir(parents=True, exist_ok=True)
    yield path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--case', action='append', choices=sorted(CASES),
                    help='run only these cases (repeatable); default: all')
    ap.add_argument('--preempt-seconds', type=float, default=60.0)
    ap.add_argument('--demos', type=int, default=10)
    ap.add_argument('--soak-minutes', type=float, default=10.0)
    ap.add_argument('--keep', metavar='DIR', help='write the cases\' logs and bags under DIR '
                                                  '(default: a temporary directory, removed)')
    args = ap.parse_args(argv)
    results = {}
    t0 = time.monotonic()
    with (tempfile.TemporaryDirectory(prefix='tp_faults_') if args.keep is None else
          _kept(args.keep)) as tmp:
        for name in args.case or DEFAULT:
            try:
                results[name] = CASES[name](tmp, args)
            except Exception as exc:  # noqa: BLE001 - one broken case must not hide the others
                print(f'[FAIL] {name}: {type(exc).__name__}: {exc}', flush=True)
                results[name] = False
    failed = [n for n, ok in results.items() if not ok]
    print(f'faults: {len(results) - len(failed)} of {len(results)} cases passed in '
          f'{time.monotonic() - t0:.0f} s' + (f'; failed: {", ".join(failed)}' if failed else ''))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
