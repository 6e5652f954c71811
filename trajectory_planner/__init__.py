"""trajectory_planner: smooth, limit-respecting joint trajectories for ROS 2 Jazzy."""
__version__ = '0.1.0'
