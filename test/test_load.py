"""Lockstep is deterministic under load: both cores busy, the same bits come out."""

import numpy as np
import pytest

from ftdob_ros.graph.launcher import busy_processes
from graph_helpers import run_graph

pytestmark = pytest.mark.graph


def test_lockstep_under_load_is_bit_identical(tmp_path, domain_id):
    _, quiet = run_graph(tmp_path, domain_id, observer='ftdob', duration=0.6, name='quiet')
    hogs = busy_processes(2, 120)
    try:
        _, loaded = run_graph(tmp_path, domain_id, observer='ftdob', duration=0.6,
                              name='loaded')
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    for field in ('t_ns', 'position', 'velocity', 'u', 'd', 'd_hat', 'x1d'):
        assert np.array_equal(getattr(quiet, field), getattr(loaded, field)), field
