"""Planning benchmarks in one run: (a), (b) from bench_splines and (c) from bench_p2p.

Run: ``.venv/bin/python benchmarks/planning.py`` (optionally ``pip install toppra ruckig`` first,
the ``bench`` extra, for the reference figures). Each figure is printed next to its reference
measured in the same run; nothing here asserts timings.
"""
import os
import platform
import sys
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def _section(name, fn):
    print(f'== {name} ==', flush=True)
    try:
        return fn()
    except Exception:                                  # report and go on with the other parts
        traceback.print_exc()
        print(f'{name}: FAILED (see the traceback above)')
        return None


def main():
    """Run every planning benchmark and print its lines; returns 0."""
    import numpy
    import scipy
    print(f'python {platform.python_version()}, numpy {numpy.__version__}, '
          f'scipy {scipy.__version__}, {os.cpu_count()} CPUs')
    import bench_splines
    results = {'splines': _section('splines (a) and (b)', bench_splines.run)}
    try:
        import bench_p2p
    except ImportError as exc:
        print(f'== p2p (c) ==\nbench_p2p not available: {exc}')
    else:
        results['p2p'] = _section('p2p (c)', bench_p2p.run)
    return 0


if __name__ == '__main__':
    sys.exit(main())
