"""The test side of era_ros.graph.runner: each test's graph lives in its tmp_path with its own ERA_HOME."""
from __future__ import annotations

from pathlib import Path

from era_ros.graph.runner import running_graph as _running_graph


def running_graph(tmp_path: Path, nodes: list[dict], namespace: str = "/env0", timeout: float = 180.0):
    return _running_graph(nodes, namespace, workdir=tmp_path, timeout=timeout,
                          env={"ERA_HOME": str(tmp_path / "era_home")})
