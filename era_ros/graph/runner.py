"""Run a node graph in the background and drive its episodes: what the demo, data collection and
evaluation all do. The graph goes through `era launch` (one process per node), so everything crosses DDS
exactly as it does for a user who starts the nodes by hand."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
import yaml
from rclpy.signals import SignalHandlerOptions

from era_ros.errors import RunStopped
from era_ros.graph.episode_client import EpisodeClient, EpisodeError


class GraphError(RunStopped):
    """The graph's launcher did not end cleanly. The first line names the failing node and its own last
    error line; the lines after it are the end of the launcher's log."""


def failure(graph: Path, log: Path, what: str) -> GraphError:
    """A GraphError whose first line says which node failed and why, in the node's own words where its
    log holds a line with "error:" (a bad parameter, a broken model folder)."""
    text = log.read_text()
    lines = text.splitlines()
    failed = next((line for line in reversed(lines) if "failed with exit code" in line and "[launch]" in line), "")
    node = failed.split("node '")[1].split("'")[0] if "node '" in failed else ""
    said = next((line.split("] ", 1)[-1] for line in reversed(lines)
                 if node and line.startswith(f"[{node}]") and "error:" in line), "")
    namespace = (yaml.safe_load(graph.read_text())["nodes"] or [{}])[0].get("namespace", str(graph))
    summary = f"the graph of {namespace} {what}"
    if failed:
        summary += f": {failed.split('] ', 1)[-1].removesuffix('; stopping the graph')}"
    if said:
        summary += f": {said}"
    return GraphError(f"{summary} (log {log})\n{text[-3000:]}")


def init_rclpy() -> bool:
    """Start rclpy for a process whose main thread waits on episodes while executors spin in threads,
    unless the caller already has; returns whether it did.

    rclpy's signal handlers stay off. On SIGTERM theirs only shut the context down, so the main thread,
    blocked on an episode, went on waiting: `era eval` ignored a SIGTERM for minutes, its graph still up
    (tests/faults/test_signals.py). The `era` entry point's SIGINT and SIGTERM handlers (or Python's own
    SIGINT one) raise KeyboardInterrupt in the main thread instead, and the graphs are stopped on the way
    out."""
    if rclpy.ok():
        return False
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    return True


@contextlib.contextmanager
def running_graph(nodes: list[dict], namespace: str = "/env0", workdir: str | Path | None = None,
                  timeout: float = 180.0, env: dict | None = None, driver_only: bool = False):
    """Yield an EpisodeClient for `namespace` once reset service, actor and reward are up (only the
    driver's reset service with ``driver_only``); stop all nodes on exit and raise GraphError if the
    launcher or any node failed."""
    with running_graphs(nodes, [namespace], workdir, timeout, env, driver_only) as clients:
        yield clients[0]


@contextlib.contextmanager
def running_graphs(nodes: list[dict], namespaces: list[str], workdir: str | Path | None = None,
                   timeout: float = 180.0, env: dict | None = None, driver_only: bool = False):
    """`nodes` in each namespace, one `era launch` per namespace, all started before any is waited for
    (their imports and model loads overlap); yields one EpisodeClient per namespace."""
    workdir = Path(workdir or tempfile.mkdtemp(prefix="era-graph-"))
    workdir.mkdir(parents=True, exist_ok=True)
    launched = []
    for namespace in namespaces:
        graph = workdir / f"graph{namespace.replace('/', '_')}.yaml"
        graph.write_text(yaml.safe_dump({"nodes": [{"namespace": namespace, **n} for n in nodes]}))
        log = graph.with_suffix(".log")
        # --exit-with-parent: a caller killed without its clean-up (SIGKILL, Python's default SIGTERM) must
        # not leave the graph running, answering the next graphs of the same namespaces.
        command = [sys.executable, "-u", "-m", "era_ros.cli", "launch", "--exit-with-parent", str(graph)]
        with open(log, "w") as out:
            launched.append((graph, log, subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT,
                                                         env={**os.environ, **(env or {})})))
    try:
        with episode_clients(namespaces) as clients:
            for client, (graph, log, proc) in zip(clients, launched):
                wait_until_up(client, graph, log, proc, timeout, driver_only)
                client.watchers.append(lambda g=graph, lg=log, p=proc: watch(g, lg, p))
            yield clients
    finally:
        failures = [stop(*entry) for entry in launched]
    failures = [f for f in failures if f]
    if failures:
        raise GraphError("\n\n".join(failures))


@contextlib.contextmanager
def attached_graphs(namespaces: list[str], timeout: float = 180.0):
    """Clients for graphs someone else started and stops (by hand, on this host or on another one of
    the same ROS_DOMAIN_ID), yielded once each graph's driver, actor and reward node are up."""
    with episode_clients(namespaces) as clients:
        for client in clients:
            client.wait_for_graph(timeout)
        yield clients


@contextlib.contextmanager
def episode_clients(namespaces: list[str]):
    """One EpisodeClient per namespace, with rclpy started for them if the caller has not."""
    own_rclpy = init_rclpy()
    clients = []
    try:
        for namespace in namespaces:
            clients.append(EpisodeClient(namespace, node_name=f"episode_client{namespace.replace('/', '_')}"))
        yield clients
    finally:
        for client in clients:
            client.close()
        if own_rclpy:
            rclpy.try_shutdown()


def wait_until_up(client: EpisodeClient, graph: Path, log: Path, proc: subprocess.Popen, timeout: float,
                  driver_only: bool) -> None:
    """Wait for the graph's reset service (and actor and reward node), but end at once with the launcher's
    log if it exits first: a node that cannot start (a bad parameter, an invalid name) stops the graph."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            client.wait_for_graph(min(2.0, max(0.1, deadline - time.monotonic())), need_reward=not driver_only,
                                  need_actor=not driver_only)
            return
        except EpisodeError:
            if proc.poll() is not None:
                raise failure(graph, log, f"stopped before it was up (exit code {proc.returncode})") from None
            if time.monotonic() > deadline:
                raise


def watch(graph: Path, log: Path, proc: subprocess.Popen) -> None:
    """Raise GraphError if the graph's launcher has ended while its episodes run: a node of it failed
    (the launcher then stops the others)."""
    if proc.poll() is not None:
        raise failure(graph, log, f"stopped while its episodes ran (exit code {proc.returncode})")


def stop(graph: Path, log: Path, proc: subprocess.Popen) -> str | None:
    """SIGINT the launcher (it stops its nodes); the failure's description, or None if all ended cleanly."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    text = log.read_text()
    if proc.returncode != 0 or "Traceback" in text:
        return str(failure(graph, log, f"ended with exit code {proc.returncode}"))
    return None
