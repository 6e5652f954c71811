"""Task-space benchmarks: planning the lab's three circles to joint space, and the kp/kv sweep.

1. Time to plan the three-circle LSPB motion (lab_3dof, 2 pi/25 rad/s^2 to 2 pi/5 rad/s) to a
   joint trajectory with IK samples at 1 kHz (20,001 samples): median of repeated runs, with and
   without the exact limit verification, next to the reference measured in the same run: the
   straightforward per-sample loop (kinematics.Robot.ik seeded by the previous solution, then the
   same quintic-Hermite joint trajectory).
2. Operational-space tracking of that circle on the simulated arm at 1 kHz (offline, no ROS),
   starting 0.02 rad off in every joint, over critically damped gains (kv = 2 sqrt(kp)): RMS EE
   error over the run, RMS and max after the initial transient (t > 1 s), next to joint-space
   PD with the same gains.

Run: .venv/bin/python benchmarks/task_space.py [--quick]
"""
import argparse
import statistics
import time

import numpy as np

from trajectory_planner import opspace
from trajectory_planner import task_space as ts
from trajectory_planner.kinematics import load_robot

Q_START = np.array([0.0, 1.2, 0.3])
CENTER = [0.55, -0.48, 0.0]
V, A = 2 * np.pi / 5, 2 * np.pi / 25


def plan_circle(robot, rate, verify):
    circ = ts.CirclePath(CENTER, [0, 0, 1], robot.fk(Q_START)[:3, 3], turns=3)
    return ts.plan_path(robot, Q_START, circ, time_law='lspb', path_velocity=V,
                        path_acceleration=A, rate=rate, verify=verify)


def reference_loop(robot, rate):
    """Per-sample IK (Robot.ik, seeded by the previous solution), then the same mapping."""
    circ = ts.CirclePath(CENTER, [0, 0, 1], robot.fk(Q_START)[:3, 3], turns=3)
    law = ts.lab_circle_law()
    t = law.times(rate)
    s = law.position(t)[:, 0]
    p = circ.position(s)
    phi = robot.task_pose(Q_START)[2]
    q = np.empty((t.size, 3))
    prev = Q_START
    for k in range(t.size):
        r = robot.ik(np.array([p[k, 0], p[k, 1], phi]), q0=prev, mode='planar', tol=1e-10,
                     seeds=1)
        q[k] = prev = r.q
    J = robot.jacobian_batch(q)[:, [0, 1, 5]]
    sd, sdd = law.velocity(t)[:, 0], law.acceleration(t)[:, 0]
    _, dp, ddp = circ.evaluate(s)
    x1 = np.column_stack([dp[:, :2], np.zeros(t.size)])
    qd = np.linalg.solve(J, (x1 * sd[:, None])[..., None])[..., 0]
    h = 1e-6
    Jd = (robot.jacobian_batch(q + h * qd)[:, [0, 1, 5]]
          - robot.jacobian_batch(q - h * qd)[:, [0, 1, 5]]) / (2 * h)
    x2 = np.column_stack([ddp[:, :2] * sd[:, None] ** 2 + dp[:, :2] * sdd[:, None],
                          np.zeros(t.size)])
    qdd = np.linalg.solve(J, (x2 - np.einsum('nij,nj->ni', Jd, qd))[..., None])[..., 0]
    return ts.quintic_hermite(t, q, qd, qdd)


def median_time(fn, repeat):
    """Median wall and process-CPU time (s) of ``fn()`` (CPU time is robust to other load)."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='fewer repetitions and gains')
    args = ap.parse_args()
    robot = load_robot('lab_3dof')
    rep = 3 if args.quick else 11
    plan_circle(robot, 1000, False)                         # warm-up (imports, caches)
    t_fast = median_time(lambda: plan_circle(robot, 1000, False), rep)
    t_ver = median_time(lambda: plan_circle(robot, 1000, True), max(3, rep // 3))
    t_ref = median_time(lambda: reference_loop(robot, 1000), 1 if args.quick else 3)
    plan = plan_circle(robot, 1000, True)
    n = plan.trajectory.breakpoints.size
    tt = np.linspace(0, plan.law.tf, 200001)
    dev = np.abs(plan.ee_position(tt) - plan.ee_desired(tt)).max()
    print('== plan the lab circle (3 turns, LSPB 5/15/20 s) to joint space, IK at 1 kHz ==')
    print(f'samples: {n}  IK continuation knots: {plan.info["ik_knots"]}  max EE deviation from '
          f'the circle (200k points): {dev:.2e} m  joint limits ratio: {plan.limits.ratio:.3f}')
    print(f'{"method":46s} {"wall ms":>9s} {"cpu ms":>8s} {"vs reference (cpu)":>19s}')
    for name, (w, c) in (('task_space.plan_path (Bernstein limit bound)', t_fast),
                         ('task_space.plan_path (+ exact check_limits)', t_ver),
                         ('reference: Robot.ik per sample + same mapping', t_ref)):
        print(f'{name:46s} {w * 1e3:9.1f} {c * 1e3:8.1f} {t_ref[1] / c:18.1f}x')
    print(f'target: under 50 ms -> {"met" if t_fast[1] < 0.05 else "NOT met"} '
          f'({t_fast[1] * 1e3:.1f} ms CPU without, {t_ver[1] * 1e3:.1f} ms with exact '
          f'verification; wall times include other processes on the machine)')
    print()
    print('== operational-space tracking of the circle, SimArm at 1 kHz, start 0.02 rad off ==')
    plan100 = plan_circle(robot, 100, True)
    gains = (25.0, 100.0, 400.0) if args.quick else (25.0, 100.0, 400.0, 1600.0)
    off = np.array([0.02, -0.02, 0.02])
    print('(the max over the whole run is the initial offset, the same for every gain: the '
          'columns after the transient, t > 1 s, are what the gains change)')
    print(f'{"kp":>7s} {"kv":>6s} | {"opspace rms m":>13s} {"rms t>1s":>9s} {"max t>1s":>9s} | '
          f'{"joint PD rms":>12s} {"rms t>1s":>9s} {"max t>1s":>9s}')
    for kp in gains:
        kv = 2 * np.sqrt(kp)
        r = opspace.simulate_task_tracking(plan100, kp, kv, q0_offset=off)
        j = opspace.simulate_task_tracking(plan100, kp, kv, mode='joint', q0_offset=off)
        late_r, late_j = r.error[r.t > 1], j.error[j.t > 1]
        print(f'{kp:7.0f} {kv:6.1f} | {r.rms:13.3e} {np.sqrt(np.mean(late_r ** 2)):9.2e} '
              f'{late_r.max():9.2e} | {j.rms:12.3e} {np.sqrt(np.mean(late_j ** 2)):9.2e} '
              f'{late_j.max():9.2e}')


if __name__ == '__main__':
    main()
