"""Bounded input: every oversized, over-nested or hostile spec or robot file is refused with one
short line and exit 2, before the expensive work (regressions of the outside fuzz)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from trajectory_planner import inputs
from trajectory_planner.errors import SpecError
from trajectory_planner.spec import load_spec, parse_spec_text, plan_spec

ROOT = Path(__file__).resolve().parents[1]
TASK_B = (ROOT / 'config' / 'task_b.yaml').read_text()


def cli(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout,
                          env=dict(os.environ))


def laughs(levels, width=9):
    """The billion-laughs document: each anchor lists ``width`` aliases of the one before."""
    text = 'a0: &a0 [' + ', '.join(['lol'] * width) + ']\n'
    for i in range(1, levels + 1):
        text += f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * width) + ']\n'
    return text


@pytest.mark.parametrize('field', ['profile', 'via_velocities', 'time_law'])
def test_billion_laughs_is_refused_at_load(field):
    text = laughs(9) + TASK_B.replace('profile: cubic', f'{field}: *a9' if field != 'profile'
                                      else 'profile: *a9')
    with pytest.raises(SpecError, match=r'expands to more than 2,000,000 values'):
        parse_spec_text(text)


def test_aliases_within_the_bound_still_load():
    # 9^5 = 59,049 values, shared: loads (and then fails as a spec field, not by size)
    doc = parse_spec_text(laughs(4))
    assert len(doc['a4']) == 9 and doc['a4'][0] is doc['a3']


@pytest.mark.parametrize('text, match', [
    (TASK_B.replace('time: 5.0', 'time: ' + '9' * 400), r'an integer of 400 digits at line 10'),
    (TASK_B.replace('time: 5.0', 'time: ' + '9' * 5000), r'an integer of 5000 digits'),
    (TASK_B + 'extra: ' + '[' * 1000 + ']' * 1000 + '\n', r'nested deeper than 32 levels'),
    ('{"a": ' + '[' * 100000 + ']' * 100000 + '}', r'nested deeper than 32 levels'),
    ('{"a": 1, "a": 2}', r'a: given twice'),
    ('{"a": ' + '9' * 50 + '}', r'an integer of 50 digits'),
])
def test_document_bounds(text, match):
    with pytest.raises(SpecError, match=match):
        parse_spec_text(text)


def test_long_values_are_echoed_short():
    spec = parse_spec_text(TASK_B.replace('profile: cubic', 'profile: ' + 'x' * 1_000_000))
    with pytest.raises(SpecError) as err:
        plan_spec(spec)
    assert len(str(err.value)) < 400 and '(1000000 characters)' in str(err.value)
    assert inputs.shorten('y' * 10) == "'yyyyyyyyyy'"
    values = list(range(1000))
    assert inputs.shorten(values).endswith(f'({len(repr(values))} characters)')


def test_files_over_the_size_limit_are_not_read(tmp_path, monkeypatch):
    big = tmp_path / 'big.yaml'
    big.write_text(TASK_B + '#' * 2000)
    monkeypatch.setattr(inputs, 'MAX_FILE_BYTES', 1000)
    with pytest.raises(SpecError, match=r'big\.yaml is 0\.00\d+ MB; files of at most 0\.001 MB'):
        load_spec(big)


def test_cli_refusals_are_one_line_and_exit_2(tmp_path):
    cases = {
        'laugh.yaml': laughs(9) + TASK_B.replace('profile: cubic', 'profile: *a9'),
        'bigint.yaml': TASK_B.replace('time: 5.0', 'time: ' + '9' * 400),
        'deep.yaml': TASK_B + 'extra: ' + '[' * 1000 + ']' * 1000 + '\n',
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        r = cli('plan', str(tmp_path / name), timeout=30)
        assert r.returncode == 2, (name, r.stderr)
        assert r.stderr.count('\n') == 1 and 'Traceback' not in r.stderr, r.stderr
    binary = tmp_path / 'robot.yaml'
    binary.write_bytes(bytes(range(256)) * 8)
    r = cli('fk', '--robot', str(binary), '--q', '0,0,0')
    assert r.returncode == 2 and 'is not UTF-8 text' in r.stderr and 'Traceback' not in r.stderr


def test_a_full_output_device_is_exit_2():
    with open('/dev/full', 'w') as full:
        r = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'plan',
                            'config/task_b.yaml'], stdout=full, stderr=subprocess.PIPE,
                           text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().endswith('writing the output: No space left on device')
    assert 'Traceback' not in r.stderr and 'Exception ignored' not in r.stderr
