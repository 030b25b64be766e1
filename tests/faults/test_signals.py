"""One SIGINT or SIGTERM ends the agent node promptly in every phase: while it loads its model, while it
idles, and in the middle of a generation (the issue's report: once in about ten runs an agent stayed up
after one SIGTERM). The default run tries each phase once, with SIGINT or SIGTERM in turn so that both
are seen; `make test-slow` runs the other pairs and then every pair ten times. And `era eval`, which starts
graphs of its own, stops them and itself on one signal (SIGTERM by default, SIGINT in `make test-slow`)."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import rclpy

from tests.faults.test_node_faults import BIN, Node, Probe

EXIT_WITHIN_S = 5.0
EVAL_EXIT_WITHIN_S = 15.0   # it stops its graph first: each node's own exit, then the launcher's
# A generation long enough to be still running one second after the turn is offered on any machine: a
# quiet one writes the tiny model's 512 tokens in 0.8 s, so use most of its 8,192 positions.
LONG_GENERATION = 7000


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """An ERA_HOME with the tiny model already written, so the loading phase is the load itself."""
    path = tmp_path_factory.mktemp("home")
    Node("era-agent-node", "/sig_init", "tiny_size:=xs", home=path, ready="policy loaded").stop()
    return path


def signal_in_phase(home, phase: str, sig: signal.Signals, attempt: int) -> None:
    ns = f"/sig_{phase}_{sig.name.lower()}_{attempt}"
    agent = Node("era-agent-node", ns, "tiny_size:=xs", f"sampling.max_new_tokens:={LONG_GENERATION}", home=home)
    if phase == "loading":
        time.sleep(random.Random(attempt).uniform(0.2, 1.2))   # the import alone takes longer
        assert not any("policy loaded" in line for line in agent.lines), "loaded already: not the loading phase"
    else:
        agent.wait_for("policy loaded", 120)
    if phase == "generating":
        rclpy.init()
        probe = Probe(ns)
        probe.offer_turn("sig", 0)
        time.sleep(1.0)   # the turn arrives and the generation is well under way
        probe.close()
        rclpy.shutdown()
        assert not any("tokens in" in line for line in agent.lines), "the generation ended before the signal"
    start = time.monotonic()
    agent.proc.send_signal(sig)
    try:
        code = agent.proc.wait(timeout=30)
    except Exception:
        agent.proc.kill()
        raise AssertionError(f"{phase}: still alive 30 s after one {sig.name}:\n{''.join(agent.lines[-20:])}")
    elapsed = time.monotonic() - start
    time.sleep(0.1)   # the reader thread takes the last lines
    assert code == 0 and not any("Traceback" in line for line in agent.lines), "".join(agent.lines[-30:])
    assert elapsed <= EXIT_WITHIN_S, f"{phase}: {elapsed:.1f} s after {sig.name}"
    print(f"[fault] {phase}: exit code 0 {elapsed:.2f} s after one {sig.name}")


def phases_and_signals():
    """Every (phase, signal) pair; the default run takes one signal per phase, alternating."""
    for i, phase in enumerate(["loading", "idle", "generating"]):
        for j, sig in enumerate([signal.SIGINT, signal.SIGTERM]):
            yield pytest.param(phase, sig, marks=[] if (i + j) % 2 == 0 else [pytest.mark.slow])


@pytest.mark.parametrize("phase, sig", list(phases_and_signals()))
def test_one_signal_stops_the_agent_node_in_every_phase(home, phase, sig):
    signal_in_phase(home, phase, sig, 0)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("phase", ["loading", "idle", "generating"])
def test_one_signal_stops_the_agent_node_in_every_phase_ten_times(home, phase, sig):
    for attempt in range(1, 11):
        signal_in_phase(home, phase, sig, attempt)


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:   # ended while we looked
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGINT, marks=pytest.mark.slow), signal.SIGTERM])
def test_one_signal_stops_era_eval_and_the_graph_it_started(tmp_path, sig):
    """`era eval` waits on episodes while DDS spins in threads; with rclpy's handlers a signal only shut the
    context down, and it went on waiting for minutes (seen in the sixth session)."""
    proc = subprocess.Popen([str(BIN / "era"), "eval", "--actor", "expert", "--suite", "low", "--subsets", "base",
                             "--episodes", "50", "--image-size", "64", "--out", str(tmp_path / "eval")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True).start()
    deadline = time.monotonic() + 180
    while not any(line.startswith("[eval]") for line in lines):   # an episode has ended: mid-run
        assert time.monotonic() < deadline and proc.poll() is None, "".join(lines[-30:])
        time.sleep(0.05)
    graph = _descendants(proc.pid)
    names = {pid: Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")[:120] for pid in graph}
    assert len(graph) >= 3, f"expected the launcher, the sim node with its expert and the reward node: {names}"
    start = time.monotonic()
    proc.send_signal(sig)
    try:
        code = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"era eval still running 60 s after one {sig.name}:\n{''.join(lines[-20:])}")
    elapsed = time.monotonic() - start
    time.sleep(0.5)
    left = sorted(pid for pid in graph if _alive(pid))
    assert not left, f"{sig.name}: processes of the graph left running: {left}"
    assert code == 130, "".join(lines[-20:])
    assert not (tmp_path / "eval" / "result.json").exists()   # no result that looks like a whole run
    assert elapsed <= EVAL_EXIT_WITHIN_S, f"{elapsed:.1f} s after {sig.name}"
    done = sum(line.startswith("[eval]") for line in lines)
    print(f"[fault] era eval: exit code 130 {elapsed:.2f} s after one {sig.name}, its graph stopped, "
          f"{done} of 50 episodes done")
