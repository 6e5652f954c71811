"""The package's public API: every exported name resolves to its one home, lazily."""
import subprocess
import sys

import trajectory_planner as tp


def test_every_exported_name_resolves_to_the_module_that_defines_it():
    for name in tp.__all__:
        obj = getattr(tp, name)
        home = getattr(obj, '__module__', None)
        if home is not None:                 # functions and classes: defined where we say
            assert home.startswith('trajectory_planner.'), (name, home)
            assert tp._WHERE[name] in home, (name, home)


def test_unknown_names_raise_attribute_error():
    try:
        tp.no_such_function  # noqa: B018 -- the attribute access is the test
    except AttributeError as exc:
        assert 'no_such_function' in str(exc)
    else:
        raise AssertionError('expected AttributeError')


def test_importing_a_leaf_module_does_not_load_the_library():
    code = ('import sys, trajectory_planner.bag; '
            'print(any(m.startswith("scipy") for m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == 'False'
