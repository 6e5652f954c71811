"""Test-wide setup: repeatable property tests, an isolated, localhost-only ROS domain for this
run; the procs fixture."""
import os

import pytest
from hypothesis import settings

from trajectory_planner.ros.graph import reserve_domain_id

# Property tests draw the same examples on every run (a fresh clone has no example database to
# replay a failure from, and CI must not go red on a draw nobody can reproduce); set
# HYPOTHESIS_PROFILE=explore to draw new ones.
settings.register_profile('repeatable', derandomize=True)
settings.register_profile('explore', derandomize=False)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'repeatable'))

# Set before any rclpy import so that every node of this run (and every child process, which
# inherits the environment) talks only to its peers on this machine in this domain. The id is
# reserved machine-wide for the life of this process (0..101: higher ids collide with the
# ephemeral port range under Fast DDS' default port mapping), so concurrent runs, demos and
# benchmarks get different domains; an id set by the caller is kept.
os.environ['ROS_DOMAIN_ID'] = str(reserve_domain_id(os.environ.get('ROS_DOMAIN_ID') or None))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)


@pytest.fixture
def procs():
    """Subprocesses a test starts (append them); any still running at the end are killed."""
    started = []
    try:
        yield started
    finally:
        for p in started:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
