"""Subcommands of ``trajectory-planner``: one module each, see :mod:`trajectory_planner.cli`."""
