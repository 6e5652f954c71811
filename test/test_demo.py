"""`trajectory-planner demo` end to end: the whole graph started by the demo itself.

In a module of its own so that no other graph (test_graph_e2e's shared one) runs beside it: on
two cores a second graph takes the CPU the demo's arm needs to track in real time.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip('rclpy')

NAMES = ['joint1', 'joint2', 'joint3']
STARTUP = 120.0


def _cli(args, env, timeout):
    return subprocess.run([sys.executable, '-m', 'trajectory_planner.cli'] + args, env=env,
                          capture_output=True, text=True, timeout=timeout)


def _demo_env():
    # without ROS_DOMAIN_ID the demo reserves a free domain of its own (not the one this test
    # process holds)
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID')
    return env


def test_demo_runs_the_lab_motions_and_writes_bag_and_plot(tmp_path):
    res = _cli(['demo', '--runs-dir', str(tmp_path), '--startup-timeout', str(STARTUP)],
               _demo_env(), 2 * STARTUP + 120)
    assert res.returncode == 0, res.stdout + res.stderr
    out = res.stdout
    for text in ('Task B waypoints: planned 5.000 s', 'limit-timed goal', 'tracking error',
                 'lost: 0', 'peaks'):
        assert text in out
    (run_dir,) = list(tmp_path.iterdir())
    assert (run_dir / 'plot.png').stat().st_size > 20000
    from trajectory_planner.bag import bag_info
    info = bag_info(str(run_dir / 'bag'))
    counts = {t['name']: t['count'] for t in info['topics']}
    assert info['complete'] and counts['/waypoints'] == 1 and counts['/goal'] == 1
    assert counts['/joint_states'] > 500 and counts['/planned_trajectory'] == 2
    # the arm as Foxglove's 3D panel needs it, readable by a second bag library
    assert counts['/tf'] > 500 and counts['/tf_static'] == 1 and counts['/robot_description'] == 1
    from rosbags.highlevel import AnyReader
    with AnyReader([run_dir / 'bag']) as reader:
        conns = [c for c in reader.connections if c.topic in ('/tf_static', '/robot_description')]
        msgs = {c.topic: reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=conns)}
    assert msgs['/robot_description'].data.startswith('<?xml')
    assert len(msgs['/tf_static'].transforms) >= 1
    # jerk-limited by default: the summary's peak |jerk| per joint against lab_3dof's 40
    # rad/s^3, and the bag's commanded accelerations agree (mean jerk between samples)
    import re
    peaks = [float(x) for x in re.findall(r'\|jerk\| ([0-9.]+) of 40 rad/s\^3', out)]
    assert len(peaks) == 3 and all(p <= 40.0 for p in peaks), out      # printed to 0.1
    assert 'WARNING: commanded jerk' not in out
    from trajectory_planner.commands.plot import load_run
    run = load_run(str(run_dir / 'bag'))
    dt = np.diff(run.cmd_t)
    jerk = np.abs(np.diff(run.cmd_qdd, axis=0)[dt > 0] / dt[dt > 0, None]).max(axis=0)
    assert run.cmd_t.size > 200 and np.all(jerk <= 40.0 * (1 + 1e-4)), jerk
    np.testing.assert_allclose(jerk, peaks, atol=0.06)          # the summary has 0.1
    # and sim_arm never had to limit the motion (only a trajectory that reached it after its
    # start, on a machine too loaded to deliver it in time, is joined at up to the limits)
    assert 'sim_arm limit hits: ' in out
    if 'reached sim_arm after their start time' not in out:
        assert 'sim_arm limit hits: 0 reports, 0 control steps limited' in out, out


def test_demo_fails_with_a_message_when_a_node_dies(tmp_path):
    params = tmp_path / 'bad.yaml'
    params.write_text('/**:\n  ros__parameters:\n    robot: no_such_robot\n')
    res = _cli(['demo', '--runs-dir', str(tmp_path / 'runs'), '--params-file', str(params),
                '--startup-timeout', '20'], _demo_env(), 60)
    assert res.returncode == 1
    assert 'exited with code' in res.stderr or 'not ready' in res.stderr


def test_demo_circle_scenario_runs_three_turns_on_the_circle(tmp_path):
    # twice the lab's speed (10 s instead of 20 s) to keep the suite short; joint control (the
    # operational mode loses track when a loaded machine stalls sim_arm and qdd saturates)
    res = _cli(['demo', '--scenario', 'circle', '--speed', '2', '--control-mode', 'joint',
                '--runs-dir', str(tmp_path), '--startup-timeout', str(STARTUP)], _demo_env(),
               2 * STARTUP + 150)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'planned 10.000 s' in res.stdout and 'EE tracking' in res.stdout
    (run_dir,) = list(tmp_path.iterdir())
    assert (run_dir / 'plot.png').stat().st_size > 20000
    from trajectory_planner.commands import plot
    from trajectory_planner.kinematics import load_robot
    from trajectory_planner.task_space import LAB_CIRCLE
    run = plot.load_run(str(run_dir / 'bag'))
    start, dur = run.plans[-1].start, run.plans[-1].duration
    assert dur == pytest.approx(10.0, abs=1e-6)
    robot = load_robot('lab_3dof')
    # the plot's circle panel: the recorded plan runs three turns about the lab's centre, and
    # its law's switches are the LSPB's at twice the speed: tb = V/a = (4 pi/5)/(8 pi/25) = 2.5 s
    # and tf - tb = 7.5 s
    (cp,) = [c for c in plot.circle_plans(run, robot) if c.index == len(run.plans) - 1]
    np.testing.assert_allclose(cp.center, LAB_CIRCLE['center'], atol=1e-6)
    assert cp.theta[-1] == pytest.approx(6 * math.pi, abs=1e-6)
    np.testing.assert_allclose(cp.switches - start, [2.5, 7.5], atol=1e-3)
    on = (run.cmd_t >= start) & (run.cmd_t <= start + dur)
    order = [run.joint_names.index(n) for n in NAMES]
    x = robot.fk_batch(run.cmd_q[on][:, order])[:, :3, 3]
    c = np.array(LAB_CIRCLE['center'])
    r0 = np.linalg.norm(robot.fk(np.array(LAB_CIRCLE['start']['positions']))[:2, 3] - c[:2])
    # commanded EE on the circle, and three full turns counter-clockwise (angle 6 pi)
    np.testing.assert_allclose(np.linalg.norm(x[:, :2] - c[:2], axis=1), r0, atol=1e-5)
    phi = np.unwrap(np.arctan2(x[:, 1] - c[1], x[:, 0] - c[0]))
    # three turns, not two or four: the streamed commands may miss the last few hundred ms of the
    # braking phase when the machine stalls the planner's timer (0.09 rad short seen)
    assert phi[-1] - phi[0] == pytest.approx(6 * math.pi, abs=0.2)
    assert np.all(np.diff(phi) > -1e-6)
    # the actual EE (ee_pose) follows the circle. The arm tracks 200 Hz setpoints streamed over
    # DDS in real time, so how closely depends on how much CPU the machine leaves the graph
    # (1-9 mm rms seen on two loaded cores); the bound catches an arm that does not follow, the
    # precise tracking is tested offline (test_control, test_opspace) and printed by the demo
    ee = (run.ee_t >= start) & (run.ee_t <= start + dur)
    dev = np.linalg.norm(run.ee_xyz[ee][:, :2] - c[:2], axis=1) - r0
    assert ee.sum() > 500 and np.sqrt(np.mean(dev ** 2)) < 2e-2


def test_circle_fastest_is_the_time_optimal_law_within_the_joint_limits():
    # --speed fastest: the IK samples of the lab circle timed by the fastest law along them;
    # the lab's LSPB law takes 20 s, and 'fastest' must beat it while keeping every joint
    # limit exactly and staying on the circle
    import argparse

    from trajectory_planner import check_limits
    from trajectory_planner.commands import demo
    from trajectory_planner.kinematics import load_robot
    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    assert parser.parse_args(['--speed', 'fastest']).speed == 'fastest'
    assert parser.parse_args(['--speed', '2']).speed == 2.0
    with pytest.raises(ValueError, match='fastest'):
        demo.circle_plan(-1.0)
    robot = load_robot('lab_3dof')
    plan = demo.circle_plan('fastest', robot)
    traj = plan.trajectory
    assert plan.info['time_law'] == 'time_optimal'
    assert traj.duration < 0.5 * demo.circle_plan(1.0, robot).trajectory.duration
    rep = check_limits(traj, robot.limits.velocity, robot.limits.acceleration)
    assert rep.ok and rep.ratio == pytest.approx(1.0, abs=1e-6)
    t = np.linspace(traj.t0, traj.tf, 2001)
    p = np.array([robot.fk(q)[:3, 3] for q in traj.position(t)])
    r = np.linalg.norm(p - np.asarray(plan.path.center), axis=1)
    np.testing.assert_allclose(r, r[0], atol=1e-5)
