"""Kinematics benchmark: puma560, ours next to the Robotics Toolbox for Python, same configurations.

Prints per-call medians of FK and FK + Jacobian, batch FK throughput for 100,000 configurations,
the toolbox's fkine / jacob0 on its own DH model (rtb.models.DH.Puma560) and, for reference, on its
compiled ETS form, the largest differences between its results and ours, and IK (ours vs
ikine_LM) on the same reachable targets. Run: .venv/bin/python benchmarks/kinematics.py
(the toolbox is in the `bench` extra: pip install roboticstoolbox-python).
"""
import statistics
import sys
import time

import numpy as np

from trajectory_planner.kinematics import load_robot, rotation_vector

N_CONFIGS = 2000
N_BATCH = 100_000
BLOCK = 50


def per_call(fn, args, blocks=None):
    """Median per-call time (s) over blocks of BLOCK calls each."""
    times = []
    args = list(args)
    nb = blocks or max(1, len(args) // BLOCK)
    for b in range(nb):
        chunk = args[(b * BLOCK) % len(args):(b * BLOCK) % len(args) + BLOCK]
        t = time.perf_counter()
        for a in chunk:
            fn(a)
        times.append((time.perf_counter() - t) / len(chunk))
    return statistics.median(times)


def us(x):
    return f'{x * 1e6:8.2f} us'


def main():
    robot = load_robot('puma560')
    rng = np.random.default_rng(2026)
    lo, hi = robot.limits.position.T
    Q = rng.uniform(lo, hi, (N_CONFIGS, robot.n))
    ql = [q for q in Q]
    print(f'puma560, {N_CONFIGS} random configurations within the joint limits '
          f'(Python {sys.version.split()[0]}, numpy {np.__version__})')
    print()
    for _ in range(200):          # warm up
        robot.fk_jacobian(ql[0])
    t_fk = per_call(robot.fk, ql)
    t_fkj = per_call(robot.fk_jacobian, ql)
    t_j = per_call(robot.jacobian, ql)
    QB = rng.uniform(lo, hi, (N_BATCH, robot.n))
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        robot.fk_batch(QB)
        runs.append(time.perf_counter() - t)
    t_batch = statistics.median(runs)
    runs = []
    for _ in range(3):
        t = time.perf_counter()
        robot.fk_jacobian_batch(QB)
        runs.append(time.perf_counter() - t)
    t_batch_j = statistics.median(runs)
    rate = N_BATCH / t_batch

    print(f'{"":34s}{"ours":>14s}{"rtb DH":>14s}{"rtb ETS (C)":>14s}')
    rtb_fk = rtb_j = rtb_ets_fk = rtb_ets_j = None
    diff_T = diff_J = None
    rtb_note = ''
    try:
        import roboticstoolbox as rtb
        puma = rtb.models.DH.Puma560()
        ets = puma.ets()
        for _ in range(20):
            puma.fkine(ql[0])
        rtb_fk = per_call(puma.fkine, ql, blocks=10)
        rtb_j = per_call(puma.jacob0, ql, blocks=10)
        rtb_ets_fk = per_call(ets.fkine, ql, blocks=20)
        rtb_ets_j = per_call(ets.jacob0, ql, blocks=20)
        diff_T = max(np.abs(puma.fkine(q).A - robot.fk(q)).max() for q in ql[:500])
        diff_J = max(np.abs(puma.jacob0(q) - robot.jacobian(q)).max() for q in ql[:500])
        rtb_version = getattr(rtb, '__version__', '?')
        rtb_note = f'roboticstoolbox-python {rtb_version}'
    except ImportError as exc:
        rtb_note = f'roboticstoolbox-python not importable ({exc}); toolbox columns empty'

    def row(label, ours, a=None, b=None):
        cells = [us(ours) if ours is not None else '',
                 us(a) if a is not None else '-', us(b) if b is not None else '-']
        print(f'{label:34s}' + ''.join(f'{c:>14s}' for c in cells))

    row('FK per call (median)', t_fk, rtb_fk, rtb_ets_fk)
    row('Jacobian per call (median)', t_j, rtb_j, rtb_ets_j)
    both_rtb = rtb_fk + rtb_j if rtb_fk is not None else None
    both_ets = rtb_ets_fk + rtb_ets_j if rtb_ets_fk is not None else None
    row('FK + Jacobian per call (median)', t_fkj, both_rtb, both_ets)
    print(f'{"batch FK, 100,000 configs":34s}{rate / 1e6:10.2f} M/s'
          f'   ({t_batch * 1e3:.1f} ms; FK + Jacobian batch {N_BATCH / t_batch_j / 1e6:.2f} M/s)')
    print()
    print(rtb_note)
    if diff_T is not None:
        print(f'largest |difference| vs rtb DH over 500 configs: pose {diff_T:.2e}, '
              f'Jacobian {diff_J:.2e}')
        print(f'per-call FK speed-up vs rtb DH fkine: {rtb_fk / t_fk:.1f}x, '
              f'vs rtb ETS fkine: {rtb_ets_fk / t_fk:.1f}x')
    print()
    checks = [('FK + Jacobian per call < 15 us', t_fkj < 15e-6),
              ('batch FK > 1e6 configs/s', rate > 1e6)]
    if diff_T is not None:
        checks += [('per-call FK >= 5x faster than rtb DH fkine', rtb_fk / t_fk >= 5),
                   ('results equal to rtb within 1e-9', max(diff_T, diff_J) <= 1e-9)]
    for label, ok in checks:
        print(f'target: {label:48s} {"met" if ok else "NOT met"}')

    # IK on the same reachable targets
    print()
    n_ik = 100
    targets = [robot.fk(q) for q in Q[:n_ik]]
    t = time.perf_counter()
    res = [robot.ik(T, rng=k) for k, T in enumerate(targets)]
    t_ours = (time.perf_counter() - t) / n_ik
    ok_ours = sum(r.success for r in res)
    print(f'IK (full pose, tol 1e-6) on {n_ik} reachable targets: ours {ok_ours}/{n_ik} '
          f'success, {t_ours * 1e3:.2f} ms per solve (median iterations '
          f'{statistics.median(r.iterations for r in res):.0f})')
    if rtb_fk is not None:
        # ikine_LM's residual is E = 0.5 e^T e (tol 1e-6 -> |e| up to 1.4e-3); tol=5e-13 asks
        # for the same |e| <= 1e-6 as ours. Every claimed success is checked with our FK.
        for tol, label in ((1e-6, 'default tol'), (5e-13, 'tol 5e-13 = |e|<=1e-6')):
            t = time.perf_counter()
            sols = [puma.ikine_LM(T, joint_limits=True, seed=k, tol=tol)
                    for k, T in enumerate(targets)]
            t_rtb = (time.perf_counter() - t) / n_ik
            ok_claimed = sum(bool(s.success) for s in sols)
            ok_true = 0
            for s, T in zip(sols, targets):
                Tq = robot.fk(s.q)
                err = max(np.linalg.norm(Tq[:3, 3] - T[:3, 3]),
                          np.linalg.norm(rotation_vector(T[:3, :3] @ Tq[:3, :3].T)))
                inside = np.all(s.q >= lo - 1e-9) and np.all(s.q <= hi + 1e-9)
                ok_true += bool(s.success) and err <= 1e-6 and inside
            print(f'  rtb ikine_LM ({label}): {ok_claimed}/{n_ik} claimed success, {ok_true}/'
                  f'{n_ik} verified (pose error <= 1e-6, within limits), '
                  f'{t_rtb * 1e3:.2f} ms per solve')
    unreachable = np.eye(4)
    unreachable[:3, 3] = (3.0, 0.0, 0.0)
    r = robot.ik(unreachable)
    print(f'unreachable target (3, 0, 0) m: ours success={r.success}, residual {r.residual:.3f}')
    if rtb_fk is not None:
        s = puma.ikine_LM(unreachable, seed=0)
        print(f'  rtb ikine_LM: success={bool(s.success)}, residual (0.5 e^T e) {s.residual:.3g}')


if __name__ == '__main__':
    main()
