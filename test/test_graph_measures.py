"""benchmarks/graph_measures: the conversion measurement returns a time (the recorder
measurement needs a recorder process and runs only in benchmarks/graph.py)."""

import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))

import graph_measures  # noqa: E402


@pytest.mark.parametrize('serialized', [False, True])
def test_bench_conversion_returns_a_time(serialized):
    ms = graph_measures.bench_conversion(n_points=200, n_joints=6, repeat=3,
                                         serialized=serialized)
    assert 0.0 < ms < 1e3
