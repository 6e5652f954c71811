"""A seeded fuzz of the command line: random options and operands for the offline commands
(plan, fk, info, plot) and invalid ones for replay, each run in this process through
``cli.main``. Every case ends with exit 0 or with exit 2 (1 where the command documents it) and a
bounded message, never an exception (a traceback in a shell), and the whole run stays within a
memory bound."""
import random
import resource
from pathlib import Path

import pytest

from trajectory_planner import cli

pytest.importorskip('rclpy')

ROOT = Path(__file__).resolve().parents[1]
CASES = 160
MAX_ERR = 4000               # characters of stderr a refusal may print (usage + one line)

NUMBERS = ['0', '1', '-1', '0.5', '1e308', '-1e308', '1e-320', 'nan', 'inf', '-inf', '9' * 400,
           '9' * 5000, 'pi', '2pi', 'pi/2', 'pi*pi', '-pi/4', 'pi/0', '1/0', '', ' ', 'x',
           '1,2', '\u00e9', '0x10', '1_000', '--', '1e', '.']
LISTS = ['0,0,0', '0.1,0.2,0.3', 'pi/2,0,-pi/4', '0,0', '0,0,0,0', 'nan,0,0', '1e400,0,0',
         ',,', '0;0;0', '0 0 0', 'a,b,c', ','.join(['0'] * 5000), '2pi,pi*pi,1']


def _files(tmp):
    """Operands of every kind: example specs, missing and odd files, real and broken bags."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from trajectory_planner.bag import BagWriter
    bag = tmp / 'run'
    w = BagWriter(str(bag))
    w.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for k in range(50):
        m = JointState(name=['joint1', 'joint2', 'joint3'], position=[0.01 * k, 0.0, 0.0],
                       velocity=[1.0, 0.0, 0.0])
        m.header.stamp.sec, m.header.stamp.nanosec = 100, k * 10_000_000
        w.write('/joint_states', serialize_message(m), 100 * 10 ** 9 + k * 10_000_000)
    w.close()
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    (tmp / 'truncated.mcap').write_bytes(data[:len(data) // 2])
    (tmp / 'garbage.mcap').write_bytes(random.Random(1).randbytes(4096))
    (tmp / 'empty.mcap').write_bytes(b'')
    (tmp / 'binary.yaml').write_bytes(bytes(range(256)) * 16)
    (tmp / 'text.yaml').write_text('just: [text\n')
    (tmp / 'dir').mkdir()
    specs = [str(p) for p in sorted((ROOT / 'config').glob('*.yaml'))
             if p.name not in ('params.yaml',)]
    odd = [str(tmp / n) for n in ('missing.yaml', 'binary.yaml', 'text.yaml', 'dir',
                                  'empty.mcap')] + ['/dev/null', '']
    bags = [str(bag), str(mcap), str(tmp / 'truncated.mcap'), str(tmp / 'garbage.mcap'),
            str(tmp / 'empty.mcap'), str(tmp / 'dir'), str(tmp / 'missing'), '/dev/null']
    return specs, odd, bags


def _plan(rng, specs, odd, tmp):
    argv = ['plan', rng.choice(specs + odd)]
    if rng.random() < 0.5:
        argv += ['--at', rng.choice(LISTS + NUMBERS)]
    elif rng.random() < 0.7:
        argv += ['--rate', rng.choice(NUMBERS + ['1e5', '1e9', '50'])]
    if rng.random() < 0.3:
        argv += ['--format', rng.choice(['json', 'csv', 'xml', ''])]
    if rng.random() < 0.2:
        argv += ['--allow-violations']
    if rng.random() < 0.2:
        argv += ['-o', rng.choice([str(tmp / 'out.json'), str(tmp / 'dir'),
                                   str(tmp / 'no' / 'such' / 'dir.json')])]
    return argv


def _fk(rng, specs, odd, tmp):
    robot = rng.choice(['lab_3dof', 'puma560', 'ur5e', 'nope', str(ROOT / 'config' / 'ur5e.urdf')]
                       + odd)
    argv = ['fk', '--robot', robot, '--q', rng.choice(LISTS + NUMBERS)]
    if rng.random() < 0.3:
        argv += ['--format', rng.choice(['text', 'json', 'yaml'])]
    if rng.random() < 0.2:
        argv += [rng.choice(['--base', '--tip']), rng.choice(['base_link', 'nope', 'x' * 5000])]
    return argv


def _info(rng, bags, tmp):
    argv = ['info', rng.choice(bags)]
    if rng.random() < 0.3:
        argv += ['--format', rng.choice(['text', 'json', 'csv'])]
    if rng.random() < 0.2:
        argv += ['--recover', rng.choice([str(tmp / f'rec{rng.randrange(10 ** 6)}'),
                                          str(tmp / 'dir'), '/dev/null'])]
    return argv


def _plot(rng, bags, tmp):
    argv = ['plot', rng.choice(bags)]
    if rng.random() < 0.5:
        argv += ['-o', rng.choice([str(tmp / 'p.png'), str(tmp / 'dir'), '/dev/full',
                                   str(tmp / 'no' / 'p.png')])]
    if rng.random() < 0.5:
        argv += ['--robot', rng.choice(['lab_3dof', 'none', 'nope', 'puma560'])]
    return argv


def _replay(rng, bags, tmp):
    """Replay cases that must be refused before any ROS traffic: a bad option or a bad bag."""
    bad = rng.choice([('--rate', ['nan', 'inf', '-1', '0', '1e9', 'x']),
                      ('--start-offset', ['-5', 'nan', 'x']),
                      ('--clock-rate', ['0', '-1', 'nan']),
                      ('--wait-timeout', ['-1', 'nan']),
                      ('--delay', ['-1', 'nan', 'inf']),
                      ('--wait-for-subscribers', ['-1', 'x']),
                      (None, None)])
    if bad[0] is None:                   # good options, a bag that cannot be read
        return ['replay', rng.choice(bags[3:])]        # garbage, empty, a directory, ...
    return ['replay', rng.choice(bags), bad[0], rng.choice(bad[1])]


def test_random_command_lines_end_in_an_exit_code_and_a_bounded_line(tmp_path, capsys):
    rng = random.Random(20261222)
    specs, odd, bags = _files(tmp_path)
    makers = [lambda: _plan(rng, specs, odd, tmp_path), lambda: _fk(rng, specs, odd, tmp_path),
              lambda: _info(rng, bags, tmp_path), lambda: _plot(rng, bags, tmp_path),
              lambda: _replay(rng, bags, tmp_path)]
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    codes = {}
    for _ in range(CASES):
        argv = rng.choice(makers)()
        try:
            rc = cli.main(argv)
        except SystemExit as exc:             # argparse: usage and one error line, exit 2
            rc = exc.code
        out, err = capsys.readouterr()
        where = f'{argv!r:.300}: exit {rc}\n{err[:600]}'
        assert rc in (0, 1, 2), where
        assert 'Traceback' not in err and len(err) <= MAX_ERR, where
        if rc == 2:
            assert 'error' in err, where
        if argv[0] == 'replay':
            assert rc == 2, where             # refused before it could play anything
        codes.setdefault(argv[0], set()).add(rc)
    grown = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert grown < 1024, f'peak RSS grew {grown:.0f} MB over {CASES} command lines'
    # the fuzz reached both outcomes of the offline commands
    for name in ('plan', 'fk', 'info', 'plot'):
        assert {0, 2} <= codes[name] | {1}, (name, codes[name])
