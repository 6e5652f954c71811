"""The services of benchmarks/graph.py: round trips of kinematics/compute_fk and compute_ik to a
kinematics process, next to the same answer computed in this process (the Python call).

* compute_fk, the same q ``n`` times, then ``n`` random q within the position limits: request ->
  response in an rclpy client (p50/p99); reference: ``queries.fk_answer`` (check, FK, Jacobian,
  singularity measures: what the service computes) on the same q here;
* compute_ik, ``n_ik`` random reachable poses (FK of random q), from the node's default start:
  round trip p50/p99; reference: ``Robot.ik`` on the same targets here (``queries.ik_target``
  of the same position and quaternion, as the service reads them).
"""

import time

import numpy as np

from trajectory_planner import queries
from trajectory_planner.kinematics import load_robot
from trajectory_planner.kinematics.rotations import quaternion_from_matrix
from trajectory_planner.ros.graph import Graph


def _ms(x, p):
    return float(np.percentile(np.asarray(x) * 1e3, p))


def _pp(x):
    return f'p50 {_ms(x, 50):.3f} p99 {_ms(x, 99):.3f} ms'


def _random_q(robot, rng, n):
    lim = np.array(robot.limits.position, dtype=float)
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    return rng.uniform(lo, hi, (n, robot.n))


def _timed(fn, args):
    out = []
    for a in args:
        t = time.perf_counter()
        fn(a)
        out.append(time.perf_counter() - t)
    return out


def run(env, line, robot_name='puma560', n=1000, n_ik=200):
    """Start a kinematics node for ``robot_name``, measure, print the lines; needs rclpy.init()."""
    import rclpy
    from trajectory_planner_interfaces.srv import ComputeFK, ComputeIK

    robot = load_robot(robot_name)
    rng = np.random.default_rng(3)
    same = [np.array([0.3, -0.4, 0.5, 0.1, 0.6, -0.2][:robot.n])] * n
    rand = list(_random_q(robot, rng, n))
    targets = [robot.fk(q) for q in _random_q(robot, rng, n_ik)]
    mode = 'planar' if robot.planar else 'pose'

    def ik_request(T):
        req = ComputeIK.Request(mode=queries.IK_MODES.index(mode))
        p, o = req.target.pose.position, req.target.pose.orientation
        p.x, p.y, p.z = (float(v) for v in T[:3, 3])
        o.x, o.y, o.z, o.w = (float(v) for v in quaternion_from_matrix(T))
        return req

    graph = Graph(['kinematics'], env=env, params={'kinematics': {'robot': robot_name}})
    node = executor = None
    results = {}
    try:
        graph.start()
        node = rclpy.create_node('bench_services')
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        fk = node.create_client(ComputeFK, 'kinematics/compute_fk')
        ik = node.create_client(ComputeIK, 'kinematics/compute_ik')
        deadline = time.monotonic() + 60.0
        while not (fk.service_is_ready() and ik.service_is_ready()):
            if time.monotonic() > deadline:
                line('services', f'not ready (dead: {graph.dead()})', '')
                return
            executor.spin_once(timeout_sec=0.05)

        def call(cli, req):
            future = cli.call_async(req)
            end = time.monotonic() + 30.0
            while not future.done():
                if time.monotonic() > end:
                    raise RuntimeError('service call timed out')
                executor.spin_once(timeout_sec=0.05)
            return future.result()

        def fk_call(q):
            res = call(fk, ComputeFK.Request(positions=q.tolist()))
            assert res.success, res.message

        t_first = time.perf_counter()
        fk_call(same[0])                                  # first call: warm-up
        results['first'] = time.perf_counter() - t_first
        results['fk_same'] = _timed(fk_call, same)
        results['fk_rand'] = _timed(fk_call, rand)
        failed = []

        def ik_call(T):
            res = call(ik, ik_request(T))
            if not res.success:
                failed.append(res.message)
        results['ik'] = _timed(ik_call, targets)
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        graph.stop()
    ref_same = _timed(lambda q: queries.fk_answer(robot, q), same)
    ref_rand = _timed(lambda q: queries.fk_answer(robot, q), rand)
    ref_ik = _timed(lambda T: robot.ik(queries.ik_target(robot, mode, T[:3, 3],
                                                         quaternion_from_matrix(T)), mode=mode),
                    targets)
    line(f'compute_fk round trip ({robot.name}), the same q x {n}', _pp(results['fk_same']),
         f'in-process fk_answer {_pp(ref_same)}')
    line(f'compute_fk round trip ({robot.name}), {n} random q', _pp(results['fk_rand']),
         f'in-process fk_answer {_pp(ref_rand)}')
    line(f'compute_ik round trip ({robot.name}, {mode}), {n_ik} random reachable poses',
         _pp(results['ik']), f'in-process Robot.ik {_pp(ref_ik)}')
    print(f'    (first compute_fk call, once the service was ready: '
          f'{results["first"] * 1e3:.1f} ms)')
    if failed:
        print(f'    {len(failed)} of {n_ik} IK requests did not converge, e.g.: {failed[0]}')
