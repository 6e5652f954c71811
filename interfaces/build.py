"""Build the interface packages under interfaces/ into a Python environment's prefix.

``make`` runs this once (and again when a file under interfaces/ changes) so that a pip install
without a ROS distribution has ``control_msgs`` (the vendored Jazzy subset) and
``trajectory_planner_interfaces``. It uses only PyPI wheels: the rosidl generators and
ament_cmake (the ``interfaces`` extra of setup.py), cmake and ninja. Each package is configured
as a standard ament_cmake package with the environment as both CMAKE_PREFIX_PATH and install
prefix, so the generated Python modules and libraries land next to the ROS wheels' own.

The one fix the wheels need is explained and applied in ``wheel_python_includes.cmake`` (an
argument of this build; no installed file is edited).

    python interfaces/build.py [--prefix PREFIX] [--build-dir DIR] [PACKAGE ...]
"""
import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import time

import numpy

HERE = pathlib.Path(__file__).resolve().parent
PACKAGES = ('control_msgs', 'tf2_msgs', 'trajectory_planner_interfaces')   # build order


def python_includes():
    """(Python include dir, numpy include dir) of the interpreter running this script."""
    return sysconfig.get_paths()['include'], numpy.get_include()


def build_package(name, prefix, build_dir, env):
    """Configure, build and install interfaces/<name> with cmake and ninja."""
    py_inc, np_inc = python_includes()
    src = HERE / name
    out = build_dir / name
    configure = [
        'cmake', '-S', str(src), '-B', str(out), '-G', 'Ninja',
        f'-DCMAKE_PREFIX_PATH={prefix}', f'-DCMAKE_INSTALL_PREFIX={prefix}',
        '-DCMAKE_BUILD_TYPE=Release', '-DBUILD_TESTING=OFF',
        f'-DPython3_EXECUTABLE={sys.executable}', '-DPython3_FIND_VIRTUALENV=ONLY',
        f'-DCMAKE_PROJECT_INCLUDE={HERE / "wheel_python_includes.cmake"}',
        f'-DTP_PYTHON_INCLUDE={py_inc}', f'-DTP_NUMPY_INCLUDE={np_inc}',
    ]
    for cmd in (configure, ['cmake', '--build', str(out)], ['cmake', '--install', str(out)]):
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
        if proc.returncode:
            sys.stdout.write(proc.stdout[-6000:])
            raise SystemExit(f'interfaces/build.py: {name}: `{" ".join(cmd[:3])} ...` failed '
                             f'(exit {proc.returncode}); full log above')


def main(argv=None):
    """Build the packages given (default: all, in order) and print the time each took."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('packages', nargs='*', help=f'default: {" ".join(PACKAGES)}')
    parser.add_argument('--prefix', default=sys.prefix,
                        help='install prefix and CMAKE_PREFIX_PATH (default: this Python\'s)')
    parser.add_argument('--build-dir', default=str(HERE.parent / 'build' / 'interfaces'))
    args = parser.parse_args(argv)
    unknown = sorted(set(args.packages) - set(PACKAGES))
    if unknown:
        parser.error(f'unknown package {unknown[0]!r}; known: {", ".join(PACKAGES)}')
    args.packages = args.packages or list(PACKAGES)
    prefix = pathlib.Path(args.prefix).resolve()
    build_dir = pathlib.Path(args.build_dir).resolve()
    bindir = pathlib.Path(sys.executable).parent
    env = dict(os.environ)
    env['PATH'] = f'{bindir}{os.pathsep}{env.get("PATH", "")}'
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['CMAKE_PREFIX_PATH'] = str(prefix)
    for tool in ('cmake', 'ninja'):
        if shutil.which(tool, path=env['PATH']) is None:
            raise SystemExit(f'interfaces/build.py: {tool} not found; install the '
                             '`interfaces` extra (pip install -e ".[ros,interfaces]")')
    total = time.monotonic()
    for name in args.packages:
        start = time.monotonic()
        build_package(name, prefix, build_dir, env)
        print(f'interfaces: built {name} in {time.monotonic() - start:.1f} s', flush=True)
    print(f'interfaces: {len(args.packages)} packages built into {prefix} in '
          f'{time.monotonic() - total:.1f} s', flush=True)


if __name__ == '__main__':
    main()
