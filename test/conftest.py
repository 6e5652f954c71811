"""Test-wide setup: an isolated, localhost-only ROS domain for this run."""
import os
import random

# Set before any rclpy import so that every node of this run (and every child process, which
# inherits the environment) talks only to its peers on this machine in this domain.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
