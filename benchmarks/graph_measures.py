"""Measurements of the ROS layer for ``graph.py``: message conversion and recorder throughput.

:func:`bench_conversion` times building (or serializing) a long JointTrajectory from a sampled
trajectory; :func:`measure_recorder` drives a recorder process with a fixed-rate joint_states
stream and reads back what it wrote.
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import rclpy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from trajectory_planner.bag import bag_info
from trajectory_planner.ros.convert import samples_to_cdr, trajectory_to_msg
from trajectory_planner.trajectory import Trajectory


def bench_conversion(n_points=1000, n_joints=6, repeat=50, serialized=False):
    """Median wall time (ms) of ``convert.trajectory_to_msg`` for an n_points x n_joints
    trajectory, or with ``serialized`` of sampling it and ``convert.samples_to_cdr`` (what the
    planner publishes).

    The trajectory is a quintic per joint; the timing includes evaluating q, qd, qdd.
    """
    rng = np.random.default_rng(0)
    T = 5.0
    q0, qf = rng.uniform(-1, 1, n_joints), rng.uniform(-1, 1, n_joints)
    d = qf - q0
    coeffs = np.zeros((6, n_joints))
    coeffs[0], coeffs[3], coeffs[4], coeffs[5] = q0, 10 * d / T ** 3, -15 * d / T ** 4, \
        6 * d / T ** 5
    traj = Trajectory.from_power_coeffs([0.0, T], coeffs)
    times = np.linspace(0.0, T, n_points)
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        if serialized:
            smp = traj.sample_at(times)
            out = samples_to_cdr(traj.joint_names, times - traj.t0, smp.q, smp.qd, smp.qdd)
        else:
            out = trajectory_to_msg(traj, times=times)
        samples.append(time.perf_counter() - t0)
    if serialized:
        out = deserialize_message(out, JointTrajectory)
    assert len(out.points) == n_points
    return float(np.median(samples) * 1e3)


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def measure_recorder(rate_hz=1000.0, duration_s=60.0, n_joints=6, output=None,
                     compression='zstd', startup_timeout=20.0):
    """Record ``joint_states`` published at ``rate_hz`` for ``duration_s`` by a recorder process.

    Starts ``python -m trajectory_planner.ros.recorder`` (own process, current ROS env), waits
    for it to subscribe, publishes JointState messages (``n_joints``) on a fixed schedule from
    this process, stops the recorder with SIGINT and reads the bag back. Returns a dict:
    ``published``, ``recorded`` (in the bag), ``lost`` (= published - recorded),
    ``recorder_lost`` (its own report), ``publish_rate_hz`` (achieved), ``cpu_percent`` (the
    recorder's user+system CPU over the publishing window, % of one core), ``bag``.
    Uses its own rclpy context (init and shutdown inside), so it can run next to other nodes.
    """
    out = output or os.path.join(tempfile.mkdtemp(prefix='recbench_'), 'bag')
    cmd = [sys.executable, '-m', 'trajectory_planner.ros.recorder', '--ros-args',
           '-p', 'topics:=[joint_states]', '-p', f'output:={out}',
           '-p', f'compression:={compression}', '--log-level', 'warn']
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    proc = subprocess.Popen(cmd)
    node = None
    try:
        node = rclpy.create_node('recorder_bench', context=context)
        pub = node.create_publisher(JointState, 'joint_states', 1000)
        deadline = time.monotonic() + startup_timeout
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError('recorder did not subscribe to joint_states in time')
            time.sleep(0.05)
        time.sleep(0.5)
        names = [f'joint{i + 1}' for i in range(n_joints)]
        msg = JointState(name=names, position=[0.0] * n_joints, velocity=[0.0] * n_joints,
                         effort=[0.0] * n_joints)
        n = int(round(rate_hz * duration_s))
        period = 1.0 / rate_hz
        cpu0 = _cpu_seconds(proc.pid)
        t0 = time.perf_counter()
        for k in range(n):
            target = t0 + k * period
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10 ** 9)
            msg.position = [k * 1e-3] * n_joints
            pub.publish(msg)
        t1 = time.perf_counter()
        time.sleep(0.5)
        cpu1 = _cpu_seconds(proc.pid)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    info = bag_info(out)
    recorded = sum(t['count'] for t in info['topics'] if t['name'] == '/joint_states')
    rec = info.get('recorder') or {}
    return {'published': n, 'recorded': recorded, 'lost': n - recorded,
            'recorder_lost': rec.get('lost'), 'publish_rate_hz': (n - 1) / (t1 - t0),
            'cpu_percent': 100.0 * (cpu1 - cpu0) / (t1 - t0), 'bag': out,
            'complete': info['complete']}
