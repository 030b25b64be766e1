"""The graph runner ends at once, with the launcher's log, when a graph stops before it is up (here: a
namespace that rcl's remap parser refuses, which `era experiment` once built from a cell's name and then
waited 180 s for)."""
import time

import pytest

from era_ros.graph.runner import GraphError, running_graph


def test_a_graph_that_cannot_start_is_reported_with_its_log_not_waited_for(tmp_path):
    start = time.monotonic()
    with pytest.raises(GraphError, match="stopped before it was up") as failure:
        with running_graph([{"name": "reward_node", "executable": "era-reward-node"}], "/bad__name",
                           workdir=tmp_path, timeout=120, driver_only=True):
            pass
    assert "Couldn't parse remap rule" in str(failure.value)
    assert time.monotonic() - start < 60
