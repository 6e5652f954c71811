"""The README's Python example runs and prints what it says."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_readme_python_api_example_runs(capsys):
    text = (ROOT / 'README.md').read_text()
    section = text.split('## Python API in a few lines', 1)[1]
    code = re.search(r'```python\n(.*?)```', section, re.S).group(1)
    exec(compile(code, 'README.md', 'exec'), {})
    out = capsys.readouterr().out.split('\n')
    assert out[0] == '[-5.] [-45.] [-180.]'
    assert out[1] == 'True'


def test_readme_names_the_two_commands():
    text = (ROOT / 'README.md').read_text()
    assert 'make demo' in text and 'make test' in text


def test_readme_states_the_planner_message_limits():
    from trajectory_planner.ros import diagnostics, inbound
    text = (ROOT / 'README.md').read_text()
    row = next(line for line in text.splitlines() if 'inbound.max_bytes(topic, max_points)' in line)
    for what in inbound.TOPICS:
        label = 'sim_arm/controller_state' if what == 'controller_state' else what
        assert re.search(rf'`{label}`[^|]*? {inbound.max_bytes(what, 1000):,}\b', row), what
    assert f'| {inbound.MAX_NAMES} (`inbound.MAX_NAMES`)' in text
    assert f'| {inbound.MAX_STRING} (`inbound.MAX_STRING`)' in text
    assert f'cut at {diagnostics.MAX_MESSAGE} characters' in text
