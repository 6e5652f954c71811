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
