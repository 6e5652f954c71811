"""The controller path of benchmarks/graph.py: sim_arm's follow_joint_trajectory against the old
joint_command stream, measured in the same run (lab_3dof).

* goal -> goal response (accepted) of an rclpy ActionClient on sim_arm/follow_joint_trajectory,
  p50/p99, from rest (each goal waits for the previous result) and preempting (a goal every
  50 ms while the previous one runs); a 1000-point trajectory goal, p99;
* sim_arm's loop rate and period jitter (its ``loop`` diagnostics) while it tracks goals;
* the controller's tracking error (controller_state ``error``) over a motion, without and with a
  300 ms SIGSTOP of the planner in the middle, with ``execution: action`` and with
  ``execution: stream`` (the reference);
* planner goals preempted at 20 Hz for ``seconds``: the largest velocity step between
  consecutive joint_states (a jump shows as a step far above amax dt), the largest finite-
  difference acceleration against amax, and the joint_states this (best-effort) client missed
  (gaps in the stamps; not the recorder's loss); the recorder runs beside the graph, and its
  bag of the preemption window is checked for loss: joint_states stamps missing from sim_arm's
  10 ms sequence, planned_trajectory messages against those this client received, and the
  recorder's own received-but-not-written count.
"""

import pathlib
import signal
import tempfile
import time

import numpy as np

from trajectory_planner.ros.graph import Client, Graph

NAMES = ['joint1', 'joint2', 'joint3']
A = [0.0, 0.0, 0.0]
B = [1.2, -0.9, 1.0]
VMAX = 2.0                       # lab_3dof
AMAX = 4.0
PUBLISH_PERIOD = 0.01            # s, sim_arm's joint_states (config/params.yaml)


def _ms(x, p):
    return float(np.percentile(np.asarray(x) * 1e3, p))


def _goal(q0, q1, n, duration):
    from control_msgs.action import FollowJointTrajectory

    from trajectory_planner import profiles
    from trajectory_planner.execution import points_for
    from trajectory_planner.ros.convert import samples_to_msg
    traj = profiles.quintic(q0, q1, tf=duration)
    t, q, qd, qdd = points_for(traj, (n - 1) / duration)
    goal = FollowJointTrajectory.Goal()
    goal.trajectory = samples_to_msg(NAMES, t, q, qd, qdd)
    return goal


def _accept_latency(client, action, goals, wait_result):
    """Seconds from send_goal_async to the goal response, stamped in the response's done
    callback (which the executor runs as the response arrives; the waiting loop spins in
    10 ms steps and would round every latency up to them)."""
    lat = []
    for goal in goals:
        answered = []
        t = time.perf_counter()
        sent = action.send_goal_async(goal)
        sent.add_done_callback(lambda _f, a=answered: a.append(time.perf_counter()))
        client.wait(sent.done, 5.0)
        if not sent.done() or not sent.result().accepted or not answered:
            continue
        lat.append(answered[0] - t)
        if wait_result:
            res = sent.result().get_result_async()
            client.wait(res.done, 10.0)
        else:
            client.spin(0.05)
    return lat


def _loop_stats(client, since):
    out = []
    for arr in client.msgs['diagnostics'][since:]:
        for st in arr.status:
            if st.name == 'sim_arm: loop':
                v = {kv.key: kv.value for kv in st.values}
                out.append((float(v['rate_hz']), float(v['period_p99_us']),
                            float(v['period_max_us'])))
    return out


def bench_action(env, line):
    """Latency and loop lines: a sim_arm process and an ActionClient here."""
    import rclpy
    from control_msgs.action import FollowJointTrajectory
    from rclpy.action import ActionClient
    graph = Graph(['sim_arm'], env=env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    client = None
    try:
        graph.start()
        client = Client(name='bench_fjt', context=ctx, keep_commands=False)
        action = ActionClient(client.node, FollowJointTrajectory,
                              'sim_arm/follow_joint_trajectory')
        client.wait(action.server_is_ready, 60.0)
        client.wait(lambda: client.msgs['joint_states'], 20.0)
        n_diag = len(client.msgs['diagnostics'])
        rest = _accept_latency(client, action, [_goal(A if k % 2 == 0 else B,
                                                      B if k % 2 == 0 else A, 50, 1.2)
                                                for k in range(20)], wait_result=True)
        ends = [B, A] * 20
        pre = _accept_latency(client, action, [_goal(A, ends[k], 50, 1.2)
                                               for k in range(40)], wait_result=False)
        client.spin(1.5)
        big = _accept_latency(client, action, [_goal(A, B if k % 2 else A, 1000, 3.0)
                                               for k in range(10)], wait_result=False)
        client.spin(1.5)
        stats = _loop_stats(client, n_diag)
        return rest, pre, big, stats
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown(context=ctx)
        graph.stop()


def _tracking(client, t0, t1):
    errs = [np.max(np.abs(m.error.positions)) for m in client.ctrl
            if t0 <= m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 <= t1]
    return max(errs) if errs else float('nan')


def bench_stall_and_preempt(env, execution, seconds, bag):
    """(tracking error without stall, with a 300 ms stall, preemption figures, bag figures)
    for one execution mode of the planner; the recorder writes the whole run to ``bag``."""
    import rclpy
    from control_msgs.msg import JointTrajectoryControllerState
    graph = Graph(['planner', 'sim_arm', 'recorder'], env=env,
                  params={'planner': {'execution': execution, 'switch_lead': 0.1},
                          'recorder': {'output': str(bag)}})
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    client = None
    try:
        graph.start()
        client = Client(name='bench_stall', context=ctx, keep_commands=False)
        client.ctrl = []
        client.node.create_subscription(JointTrajectoryControllerState,
                                        'sim_arm/controller_state', client.ctrl.append, 100)
        client.wait_ready(60.0)
        errs = []
        for stall in (False, True):
            for target in (B, A):
                plan, _, _ = client.send_goal(NAMES, target)
                t0 = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
                dur = plan.points[-1].time_from_start.sec + \
                    plan.points[-1].time_from_start.nanosec * 1e-9
                if stall and target is A:
                    client.wait(lambda t0=t0: client.now() > t0 + 0.3, 5.0)
                    graph.signal('planner', signal.SIGSTOP)
                    client.spin(0.3)
                    graph.signal('planner', signal.SIGCONT)
                client.wait_settled(target, NAMES, dur + 10.0, tol=0.01)
                client.spin(0.5)
                if target is A:
                    errs.append(_tracking(client, t0 + 0.15, t0 + dur))
        # preempting at 20 Hz: alternate between two goals so that every one replaces a motion
        n0 = len(client.msgs['joint_states'])
        p0 = len(client.msgs['planned_trajectory'])
        t_first = client.now()
        end = time.monotonic() + seconds
        k = 0
        while time.monotonic() < end:
            msg = client.JointState(name=NAMES, position=[float(x) for x in
                                                          (B if k % 2 else [0.3, -0.2, 0.4])])
            client.goal_pub.publish(msg)
            k += 1
            client.spin(0.05)
        client.spin(2.0)
        t_last = client.now()
        plans = len(client.msgs['planned_trajectory']) - p0     # reliable: every one published
        js = client.msgs['joint_states'][n0:]
        t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in js])
        qd = np.array([m.velocity for m in js])
        q = np.array([m.position for m in js])
        order = np.argsort(t)
        t, q, qd = t[order], q[order], qd[order]
        dt = np.diff(t)
        keep = dt > 0
        acc = np.abs(np.diff(qd, axis=0))[keep] / dt[keep, None]
        # sim_arm publishes every 10 ms (publish_rate 100 Hz): the stamps this client missed
        missing = int(round((t[-1] - t[0]) / PUBLISH_PERIOD)) + 1 - len(np.unique(t))
        vel = np.abs(np.diff(q, axis=0))[keep] / dt[keep, None]      # a jump in q shows here
        preempt = (k, float(acc.max()), missing, len(js), float(vel.max()))
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown(context=ctx)
        graph.stop(order=['planner', 'sim_arm', 'recorder'])    # the recorder sees the end
    return errs, preempt, bag_loss(bag, t_first, t_last, plans)


def bag_loss(bag, t_first, t_last, plans):
    """What the bag lost of the preemption window [t_first, t_last] (ROS time, s): joint_states
    stamps missing from sim_arm's 10 ms sequence, planned_trajectory messages in the window
    against the ``plans`` this client received (reliable), and the recorder's own count of
    messages it received but did not write."""
    from trajectory_planner.bag_reader import bag_info, read_messages
    from trajectory_planner.cdr import header_stamp
    stamps, n_plans = [], 0
    for m in read_messages(bag, ['/joint_states', '/planned_trajectory']):
        ts = header_stamp(m.data)
        if m.topic == '/joint_states':
            stamps.append(ts)
        elif t_first <= ts <= t_last:
            n_plans += 1
    t = np.unique(np.array(stamps))
    t = t[(t >= t_first) & (t <= t_last)]
    missing = int(round((t[-1] - t[0]) / PUBLISH_PERIOD)) + 1 - t.size if t.size else -1
    rec = bag_info(bag)['recorder'] or {}
    return missing, t.size, n_plans, plans, rec.get('lost')


def run(env, line, preempt_seconds=30.0):
    """Print the controller lines (``line(name, ours, reference, target)``)."""
    rest, pre, big, stats = bench_action(env, line)
    line('goal -> FollowJointTrajectory accepted, from rest (p50 / p99)',
         f'{_ms(rest, 50):.2f} / {_ms(rest, 99):.2f} ms', '', 'p99 <= 10 ms')
    line('goal -> FollowJointTrajectory accepted, preempting at 20 Hz (p50 / p99)',
         f'{_ms(pre, 50):.2f} / {_ms(pre, 99):.2f} ms',
         'stream: preempting goal -> planned_trajectory above', 'p99 <= 10 ms')
    line('1000-point FollowJointTrajectory goal -> accepted (p99)', f'{_ms(big, 99):.2f} ms',
         '', '')
    if stats:
        rate = np.array([s[0] for s in stats])
        line('sim_arm loop while tracking goals (rate, period p99 jitter, max)',
             f'{rate.min():.1f} Hz, {max(s[1] for s in stats):.0f} us, '
             f'{max(s[2] for s in stats) / 1e3:.1f} ms',
             'stream: sim_arm loop line above', '>= 980 Hz')
    with tempfile.TemporaryDirectory(prefix='tp_bench_bag_') as tmp:
        results = {mode: bench_stall_and_preempt(env, mode, preempt_seconds,
                                                 pathlib.Path(tmp) / f'preempt_{mode}')
                   for mode in ('action', 'stream')}
    (a0, a1), (s0, s1) = results['action'][0], results['stream'][0]
    line('tracking error max |reference - q| over a motion, no stall / 300 ms planner stall',
         f'{1e3 * a0:.2f} / {1e3 * a1:.2f} mrad', f'stream: {1e3 * s0:.2f} / {1e3 * s1:.2f} mrad',
         'stall changes it < 1 mrad')
    for mode in ('action', 'stream'):
        k, acc, lost, n, vel = results[mode][1]
        line(f'{mode}: {k} goals preempted at 20 Hz: max |dq/dt|, |dqd/dt| on joint_states',
             f'{vel:.4f} rad/s (vmax {VMAX:g}), {acc:.4f} rad/s^2 (amax {AMAX:g})',
             f'{n} received, {lost} missed (best effort)', '<= vmax, <= amax')
        missing, n_js, n_plans, plans, rec_lost = results[mode][2]
        line(f'{mode}: the bag of those {preempt_seconds:g} s: joint_states missing, '
             f'planned_trajectory',
             f'{missing} of {n_js + missing} missing, {n_plans} of {plans} plans, '
             f'recorder lost {rec_lost}', 'plans: as this client received them', 'nothing lost')
