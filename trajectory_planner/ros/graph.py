"""Start and stop the graph's nodes as separate processes (for ``demo``, tests and benchmarks).

Each node runs as ``python -c 'from trajectory_planner.ros.<node> import main; main()' --ros-args
--params-file FILE -p k:=v ...`` in its own process group, with the environment of
:func:`private_env`: a ROS_DOMAIN_ID of its own (random unless one is set) and localhost-only
discovery, so that runs on one machine do not see each other. :meth:`Graph.stop` ends every process
with SIGINT (the nodes finish cleanly, the recorder closes its bag), then SIGTERM, then SIGKILL,
each step bounded in time. Nothing here waits without a timeout.

Example::

    with Graph(['planner', 'sim_arm'], params_file='config/params.yaml') as g:
        ...                     # talk to the nodes with rclpy in this process (same env)
    print(g.returncodes)
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

NODES = ('planner', 'sim_arm', 'kinematics', 'recorder', 'replay')


def default_params_file():
    """The package's config/params.yaml (source checkout or installed share/ directory)."""
    here = Path(__file__).resolve().parents[2] / 'config' / 'params.yaml'
    if here.exists():
        return str(here)
    installed = Path(sys.prefix) / 'share' / 'trajectory_planner' / 'config' / 'params.yaml'
    return str(installed) if installed.exists() else None


def private_env(domain_id=None, base=None):
    """Environment for an isolated graph: own ROS_DOMAIN_ID and localhost-only discovery.

    ``domain_id`` None keeps ROS_DOMAIN_ID when the environment sets one, else picks one at
    random in 1..101 (the range Fast DDS allows with its default ports).
    """
    env = dict(os.environ if base is None else base)
    if domain_id is None:
        domain_id = env.get('ROS_DOMAIN_ID') or random.SystemRandom().randint(1, 101)
    env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def node_command(name, params_file=None, params=None, remap=None, ros_args=()):
    """argv that runs node ``name`` with a params file, ``-p`` overrides and ``-r`` remaps."""
    code = (f'import sys; from trajectory_planner.ros.{name} import main; '
            f'sys.exit(main() or 0)')
    argv = [sys.executable, '-c', code, '--ros-args']
    if params_file:
        argv += ['--params-file', str(params_file)]
    for key, value in (params or {}).items():
        argv += ['-p', f'{key}:={_param_text(value)}']
    for src, dst in (remap or {}).items():
        argv += ['-r', f'{src}:={dst}']
    argv += list(ros_args)
    return argv


def _param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    return str(value)


class Graph:
    """A set of node processes started together and stopped together.

    Parameters
    ----------
    nodes : sequence of str
        Node modules under ``trajectory_planner.ros`` (see :data:`NODES`).
    params_file : str, optional
        ``--params-file`` for every node (default: :func:`default_params_file`).
    params : dict, optional
        ``{node: {name: value}}`` overrides passed as ``-p name:=value``.
    remap : dict, optional
        ``{node: {from: to}}`` remappings.
    env : dict, optional
        Environment (default :func:`private_env`); ``self.env`` is what the processes got.
    log_dir : str, optional
        Each node's stdout/stderr go to ``<log_dir>/<node>.log`` (default: a pipe that is
        discarded, so that logs cannot block a child).
    """

    def __init__(self, nodes=('planner', 'sim_arm', 'kinematics'), params_file=None, params=None,
                 remap=None, env=None, log_dir=None):
        self.nodes = list(nodes)
        self.params_file = params_file if params_file is not None else default_params_file()
        self.params = params or {}
        self.remap = remap or {}
        self.env = env if env is not None else private_env()
        self.log_dir = Path(log_dir) if log_dir else None
        self.procs = {}
        self.returncodes = {}
        self._logs = []

    def start(self):
        """Start every node; returns self."""
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        for name in self.nodes:
            argv = node_command(name, self.params_file, self.params.get(name),
                                self.remap.get(name))
            if self.log_dir:
                out = open(self.log_dir / f'{name}.log', 'wb')    # noqa: SIM115 - closed in stop
                self._logs.append(out)
            else:
                out = subprocess.DEVNULL
            self.procs[name] = subprocess.Popen(argv, env=self.env, stdout=out,
                                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                                start_new_session=True)
        return self

    def dead(self):
        """{name: returncode} of the nodes that have already exited."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def log_tail(self, name, lines=20):
        """Last lines of a node's log (empty without ``log_dir``)."""
        if not self.log_dir:
            return ''
        path = self.log_dir / f'{name}.log'
        if not path.exists():
            return ''
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])

    def signal(self, name, sig):
        """Send ``sig`` to one node's process group."""
        p = self.procs[name]
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout=5.0, order=None):
        """SIGINT every node, then SIGTERM, then SIGKILL; each step waits at most ``timeout``.

        ``order`` (node names) are interrupted first, one after the other (e.g. the recorder
        last so that it sees everything). Returns {name: returncode}.
        """
        names = [n for n in (order or []) if n in self.procs]
        names += [n for n in self.procs if n not in names]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [n for n in names if self.procs[n].poll() is None]
            if not alive:
                break
            for n in alive:
                self.signal(n, sig)
            deadline = time.monotonic() + timeout
            for n in alive:
                try:
                    self.procs[n].wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for n, p in self.procs.items():
            if p.poll() is None:                 # SIGKILL did not take (should not happen)
                try:
                    p.wait(1.0)
                except subprocess.TimeoutExpired:
                    pass
            self.returncodes[n] = p.returncode
        for f in self._logs:
            f.close()
        self._logs = []
        return dict(self.returncodes)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False


def wait_for(condition, timeout, spin=None, period=0.01):
    """Call ``spin(period)`` (or sleep) until ``condition()`` is true or ``timeout`` s pass.

    Returns the last value of ``condition()``.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return value
        if spin is not None:
            spin(period)
        else:
            time.sleep(period)
