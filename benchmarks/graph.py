"""Graph figures from one run: planner latency, sim_arm loop, recorder loss/CPU, conversion.

    .venv/bin/python benchmarks/graph.py [--goals 200] [--recorder-seconds 60]

1. Latency over ``--goals`` requests to a planner process for a 6-joint arm (puma560) with 10 via
   points (untimed ``waypoints``: timed from the limits), and as many point-to-point ``goal``s:
   publish -> ``planned_trajectory`` received, and publish -> first ``joint_command`` of the new
   plan received (p50/p99). Each request starts from the arm at rest (tiny motions, so that
   the next one can follow as soon as the previous plan has ended; the planning work does not
   depend on the size of the motion); then as many that each replace a
   running plan ("preempting": planned from the moving setpoint, one every 0.1 s). Reference:
   publish -> the planner's rejection on ``/diagnostics`` for a goal outside the limits (DDS both
   ways plus validation, no planning), and the planner's work per request alone in this
   process (plan, position check, sampling, serialization, on the same small motions).
2. sim_arm at 1 kHz: achieved loop rate and period jitter from its ``loop`` diagnostics while it
   tracks the planner's commands. Reference: a bare Python loop sleeping to 1 kHz deadlines in
   this process.
3. recorder at 1 kHz ``joint_states`` (6 joints) for ``--recorder-seconds``: loss and CPU
   (``graph_measures.measure_recorder``); reference: the publisher's achieved rate.
4. A 1000-point 6-joint trajectory to a JointTrajectory (``graph_measures.bench_conversion``);
   reference: the same message built point by point through the checked message setters. And
   to the serialized message the planner publishes (``samples_to_cdr``); reference: the Python
   message above plus rclpy's ``serialize_message``.
5. The controller path (``graph_controller``): FollowJointTrajectory goal -> accepted p50/p99
   from rest and preempting, a 1000-point goal, sim_arm's loop while tracking goals, the
   tracking error over a motion without and with a 300 ms planner stall, and goals preempted at
   20 Hz (velocity steps, lost joint_states), each next to the streaming path (sections 1-2 use
   ``execution: stream``).
6. The services (``graph_services``): kinematics/compute_fk round trips, the same q 1,000
   times, then 1,000 random q, and kinematics/compute_ik round trips to 200 random reachable
   poses, each next to the same answer computed in this process (``--services-only``: just
   these lines).
7. The joint_command stream while inputs of every size arrive (``graph_inputs``): the gaps
   between its stamps under the seeded malformed messages of ``trajectory_planner.ros.fuzz``
   and under back-to-back ``planner/plan`` calls, next to the same stream with no input
   (``--inputs-only``: just these lines).
Targets: latency p99 < 10 ms; loop rate >= 98 % of 1 kHz; zero loss; conversion < 3 ms.
"""

import argparse
import gc
import os
import sys
import time

import numpy as np

from trajectory_planner.ros.graph import Client, Graph, private_env


def pct(x, p):
    return float(np.percentile(np.asarray(x) * 1e3, p))


def line(name, ours, ref, target=''):
    print(f'{name:<72} {ours:<30} {ref:<42} {target}')


def random_vias(rng, lim, n_points):
    lo, hi = lim[:, 0], lim[:, 1]
    mid, half = 0.5 * (lo + hi), 0.25 * (hi - lo)
    return mid + half * rng.uniform(-1, 1, (n_points, lim.shape[0]))


def _first_after(client, key, n0, stamp):
    """Index of the first message of ``key`` after n0 stamped at or after ``stamp``, or None."""
    for j in range(n0, len(client.msgs[key])):
        if client.stamp(key, j) >= stamp:
            return j
    return None


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _request(client, kind, names, lim, rng, i, around=None):
    """(publisher, what, message) of one request; ``around``: small motions near it."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    if kind == 'waypoints':
        msg = JointTrajectory(joint_names=names)
        Q = random_vias(rng, lim, 10) if around is None else \
            around + 2e-4 * rng.uniform(-1, 1, (10, len(names)))
        for q in Q:
            msg.points.append(JointTrajectoryPoint(positions=q.tolist(),
                                                   time_from_start=Duration()))
        return client.waypoints_pub, 'waypoints', msg
    q = random_vias(rng, lim, 1)[0] if around is None else \
        around + 2e-3 * rng.uniform(-1, 1, len(names))
    if kind == 'reject':
        q[-1] = lim[-1, 1] + 0.1 + 1e-4 * i          # distinct reasons (no throttling)
    return client.goal_pub, 'goal', client.JointState(name=names, position=q.tolist())


def bench_latency(client, names, lim, n_goals, rng, from_rest):
    """{kind: (plan latencies, first-command latencies, failures)}.

    from_rest: every request starts from the arm at rest (small motions, the next one sent once
    the previous plan has ended); otherwise requests follow each other every ~20 ms and each
    replaces a running plan (planned from the moving setpoint).
    """
    kinds = ('waypoints', 'goal', 'reject') if from_rest else ('waypoints', 'goal')
    out = {}
    for kind in kinds:
        plan_lat, cmd_lat, failures, sizes, decode = [], [], [], [], []
        n_diag0 = len(client.msgs['diagnostics'])
        for i in range(n_goals):
            gc.freeze()      # the stored messages never get traversed by a collection again
            around = None
            if from_rest:
                state = client.last_state()
                around = state[0] if state is not None else 0.5 * (lim[:, 0] + lim[:, 1])
            pub, what, msg = _request(client, kind, names, lim, rng, i, around)
            n_plan = len(client.msgs['planned_trajectory'])
            n_cmd = len(client.msgs['joint_command'])
            n_diag = len(client.msgs['diagnostics'])
            t_pub = time.monotonic()
            pub.publish(msg)
            if kind == 'reject':
                def rejected(n_diag=n_diag, what=what):
                    return [k for k, st in client.statuses(n_diag, what)
                            if st.message.startswith('rejected')]
                found = client.wait(rejected, 2.0)
                if found:
                    plan_lat.append(client.recv['diagnostics'][found[0]] - t_pub)
                else:
                    failures.append('timeout')
                continue
            got = client.wait(lambda n_plan=n_plan: len(client.msgs['planned_trajectory'])
                              > n_plan, 2.0)
            if not got:
                failures.append(next((st.message for _, st in client.statuses(n_diag, what)),
                                     'timeout'))
                continue
            plan_lat.append(client.recv['planned_trajectory'][n_plan] - t_pub)
            t_dec = time.perf_counter()
            plan = client.plan(n_plan)              # decoded after the receipt time was taken
            decode.append(time.perf_counter() - t_dec)
            sizes.append(len(plan.points))
            stamp = _stamp(plan)
            j = client.wait(lambda n_cmd=n_cmd, stamp=stamp: _first_after(
                client, 'joint_command', n_cmd, stamp), 2.0)
            if j is not None:
                cmd_lat.append(client.recv['joint_command'][j] - t_pub)
            if from_rest:
                last = plan.points[-1].time_from_start
                client.spin(last.sec + last.nanosec * 1e-9 + 0.03)
            else:
                client.spin(0.1)            # no backlog: one request at a time
        client.spin(0.2)
        handling = [float(kv.value) * 1e-3 for _, st in client.statuses(n_diag0, kind)
                    for kv in st.values if kv.key == 'handling_ms']
        out[kind] = (plan_lat, cmd_lat, failures, sizes, decode, handling)
    return out


def bench_plan_call(names, lim, vmax, amax, n, rng):
    """The planner's work per request from rest, without ROS: plan, check the position limits,
    sample at 100 Hz and serialize (s lists for 10 via points and for point to point)."""
    from trajectory_planner.limits import check_position_limits
    from trajectory_planner.multipoint import plan_via
    from trajectory_planner.profiles import trapezoid_from_state
    from trajectory_planner.ros.convert import samples_to_cdr

    def publishable(tr):
        check_position_limits(tr, lim)
        smp = tr.sample_at(tr.times(100.0))
        samples_to_cdr(names, smp.t - tr.t0, smp.q, smp.qd, smp.qdd)

    via, p2p = [], []
    mid = 0.5 * (lim[:, 0] + lim[:, 1])
    for _ in range(n):
        # the same small motions as the requests from rest (the sampling depends on the size)
        Q = mid + 2e-4 * rng.uniform(-1, 1, (11, len(names)))
        t0 = time.perf_counter()
        publishable(plan_via(Q, None, 'cubic', vmax, amax, joint_names=names))
        via.append(time.perf_counter() - t0)
        q0, qf = mid, mid + 2e-3 * rng.uniform(-1, 1, len(names))
        t0 = time.perf_counter()
        publishable(trapezoid_from_state(q0, np.zeros(len(names)), qf, vmax, amax,
                                         joint_names=names))
        p2p.append(time.perf_counter() - t0)
    return via, p2p


def bare_loop(seconds=3.0, rate=1000.0):
    period = 1.0 / rate
    n = int(seconds * rate)
    starts = np.empty(n)
    t0 = time.perf_counter()
    for k in range(n):
        deadline = t0 + k * period
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                break
            if left > 2e-4:
                time.sleep(left - 1e-4)
        starts[k] = time.perf_counter()
    dt = np.diff(starts)
    return (n - 1) / (starts[-1] - starts[0]), float(np.percentile(np.abs(dt - period), 99) * 1e6)


def sim_loop_stats(client):
    out = []
    for arr in client.msgs['diagnostics']:
        for st in arr.status:
            if st.name == 'sim_arm: loop':
                out.append({kv.key: kv.value for kv in st.values})
    return out


def naive_conversion(n_points=1000, n_joints=6, repeat=20):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    t = np.linspace(0, 5, n_points)
    q = np.sin(t)[:, None] * np.ones(n_joints)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        msg = JointTrajectory(joint_names=[f'j{i}' for i in range(n_joints)])
        for k in range(n_points):
            sec = int(t[k])
            msg.points.append(JointTrajectoryPoint(
                positions=q[k].tolist(), velocities=q[k].tolist(), accelerations=q[k].tolist(),
                time_from_start=Duration(sec=sec, nanosec=int((t[k] - sec) * 1e9))))
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def serialize_reference(n_points=1000, n_joints=6, repeat=20):
    """Median ms of rclpy's serialize_message for the Python message of bench_conversion."""
    from rclpy.serialization import serialize_message

    from trajectory_planner.ros.convert import samples_to_msg
    t = np.linspace(0, 5, n_points)
    q = np.sin(t)[:, None] * np.ones(n_joints)
    msg = samples_to_msg([f'j{i}' for i in range(n_joints)], t, q, q, q)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        serialize_message(msg)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def set_fifo(pid, priority):
    """SCHED_FIFO ``priority`` for every thread of process ``pid`` (as ``chrt -a -f -p``);
    returns the number of threads changed (0 without the privilege)."""
    done = 0
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            os.sched_setscheduler(int(task), os.SCHED_FIFO, os.sched_param(priority))
            done += 1
        except (PermissionError, ProcessLookupError, OSError):
            pass
    return done


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--goals', type=int, default=200)
    ap.add_argument('--recorder-seconds', type=float, default=60.0)
    ap.add_argument('--preempt-seconds', type=float, default=30.0,
                    help='s of goals preempted at 20 Hz through each execution path')
    ap.add_argument('--robot', default='puma560')
    ap.add_argument('--realtime-priority', type=int, default=0,
                    help='SCHED_FIFO priority for all threads of the planner and sim_arm '
                         'processes, as chrt -a -f would on a control host (0 = off); in '
                         "section 7 the planner's joint_command thread only")
    ap.add_argument('--services-only', action='store_true',
                    help='only the compute_fk / compute_ik round trips (section 6)')
    ap.add_argument('--inputs-only', action='store_true',
                    help='only the joint_command stream under inputs (section 7)')
    args = ap.parse_args()

    env = private_env()
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    import rclpy
    from graph_measures import bench_conversion, measure_recorder
    from rclpy.signals import SignalHandlerOptions

    from trajectory_planner.kinematics import load_robot

    robot = load_robot(args.robot)
    names = list(robot.joint_names)
    lim = np.asarray(robot.limits.position, dtype=float)
    vmax = np.asarray(robot.limits.velocity, dtype=float)
    amax = np.asarray(robot.limits.acceleration, dtype=float)
    rng = np.random.default_rng(1)
    print(f'graph benchmark: robot {robot.name} ({len(names)} joints), ROS_DOMAIN_ID='
          f'{env["ROS_DOMAIN_ID"]}, python {sys.version.split()[0]}, {os.cpu_count()} CPUs')
    print(f'{"":<72} {"ours":<30} {"reference (same run)":<42} target')

    from graph_inputs import run as inputs_lines
    from graph_services import run as services_lines
    if args.inputs_only:
        inputs_lines(env, line, realtime_priority=args.realtime_priority)
        return 0
    if args.services_only:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        try:
            services_lines(env, line, args.robot)
        finally:
            rclpy.try_shutdown()
        return 0

    # conversion first (no graph running)
    conv = bench_conversion(1000, 6)
    naive = naive_conversion()
    line('1000x6 trajectory -> JointTrajectory', f'{conv:.2f} ms (median)',
         f'{naive:.2f} ms point by point ({naive / conv:.0f}x)', '< 3 ms')
    cdr = bench_conversion(1000, 6, serialized=True)
    ser = serialize_reference()
    line('1000x6 trajectory -> serialized JointTrajectory (CDR, as published)',
         f'{cdr:.2f} ms (median)',
         f'{conv + ser:.2f} ms as above + serialize_message ({(conv + ser) / cdr:.0f}x)',
         '< 3 ms')

    from trajectory_planner.ros.runtime import quiet_gc
    quiet_gc()                 # as in the planner process (and for the client's stored messages)
    via_call, p2p_call = bench_plan_call(names, lim, vmax, amax, 50, rng)

    robot_param = {'robot': args.robot}
    q_home = (0.5 * (lim[:, 0] + lim[:, 1])).tolist()
    # the old streaming path (joint_command), the reference of the controller lines below
    graph = Graph(['planner', 'sim_arm'], env=env,
                  params={'planner': dict(robot_param, execution='stream'),
                          'sim_arm': dict(robot_param, initial_positions=q_home)})
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    client = None
    try:
        services_lines(env, line, args.robot)
        graph.start()
        if args.realtime_priority > 0:
            time.sleep(1.0)          # let the DDS threads start, then raise them all
            for name in ('planner', 'sim_arm'):
                k = set_fifo(graph.procs[name].pid, args.realtime_priority)
                print(f'{name}: SCHED_FIFO {args.realtime_priority} on {k} threads')
        # the measuring client keeps the streams serialized: its own Python decoding would
        # compete with the planner for the 2 CPUs (decoded on demand, after the receipt time)
        client = Client(name='bench_client',
                        raw=('planned_trajectory', 'joint_command', 'joint_states'))
        if not client.wait_ready(timeout=30.0):
            print(f'error: graph not ready (dead: {graph.dead()})', file=sys.stderr)
            return 1
        client.spin(0.5)
        lat = bench_latency(client, names, lim, args.goals, rng, from_rest=True)
        moving = bench_latency(client, names, lim, args.goals, rng,
                               from_rest=False)
        client.spin(1.5)
        loop = sim_loop_stats(client)
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()
        graph.stop()
    ref = lat['reject'][0]
    rows = [(lat, kind, label, call) for kind, label, call in (
        ('waypoints', '10 via points', via_call), ('goal', 'point to point', p2p_call))]
    rows += [(moving, kind, label + ', preempting', call) for _, kind, label, call in rows]
    for res, kind, label, call in rows:
        plan_lat, cmd_lat, fails, sizes, decode, handling = res[kind]
        if not plan_lat:
            line(f'{kind} -> planned_trajectory', 'no plans', f'failures: {fails[:3]}')
            continue
        label += f', {np.median(sizes):.0f}-point plans'
        line(f'{kind} ({label}) -> planned_trajectory',
             f'p50 {pct(plan_lat, 50):.2f} p99 {pct(plan_lat, 99):.2f} ms',
             f'reject p50 {pct(ref, 50):.2f} p99 {pct(ref, 99):.2f} ms', 'p99 < 10 ms')
        line(f'{kind} ({label}) -> first joint_command',
             f'p50 {pct(cmd_lat, 50):.2f} p99 {pct(cmd_lat, 99):.2f} ms',
             f'same work, no ROS p50 {pct(call, 50):.2f} p99 {pct(call, 99):.2f} ms',
             'p99 < 10 ms')
        print(f'    (receipt of the serialized message; decoding it in Python afterwards: '
              f'p50 {pct(decode, 50):.2f} p99 {pct(decode, 99):.2f} ms; inside the planner, '
              f'callback -> plan published: '
              + (f'p50 {pct(handling, 50):.2f} p99 {pct(handling, 99):.2f} ms' if handling
                 else 'not reported') + f'; slowest of {len(plan_lat)} requests to the plan: '
              f'{pct(plan_lat, 100):.2f} ms)')
        if fails:
            print(f'    {len(fails)} {kind} requests not planned, e.g.: {fails[0]}')
    bare_rate, bare_p99 = bare_loop()
    if loop:
        last = loop[-1]
        rates = [float(s['rate_hz']) for s in loop]
        line('sim_arm loop at 1 kHz (while tracking)',
             f'{np.median(rates):.1f} Hz, jitter p99 {float(last["period_p99_us"]):.0f} us',
             f'bare loop {bare_rate:.1f} Hz, p99 {bare_p99:.0f} us', '>= 980 Hz')
        print(f'    sim_arm period std {last["period_std_us"]} us, max {last["period_max_us"]} us,'
              f' overruns {last["overruns"]} ({len(loop)} reports)')
    else:
        line('sim_arm loop at 1 kHz', 'no loop diagnostics received', '')
    from graph_controller import run as controller_lines
    controller_lines(env, line, args.preempt_seconds)
    inputs_lines(env, line, realtime_priority=args.realtime_priority)
    rec = measure_recorder(rate_hz=1000.0, duration_s=args.recorder_seconds, n_joints=6)
    line(f'recorder 1 kHz joint_states, {args.recorder_seconds:g} s',
         f'lost {rec["lost"]} of {rec["published"]}, CPU {rec["cpu_percent"]:.0f} %',
         f'published at {rec["publish_rate_hz"]:.1f} Hz', 'zero loss')
    return 0


if __name__ == '__main__':
    sys.exit(main())
