"""Test-wide setup: an isolated, localhost-only ROS domain for this run; the procs fixture."""
import os
import random

import pytest

# Set before any rclpy import so that every node of this run (and every child process, which
# inherits the environment) talks only to its peers on this machine in this domain.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))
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
