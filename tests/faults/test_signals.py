"""One SIGINT or SIGTERM ends the agent node promptly in every phase: while it loads its model, while it
idles, and in the middle of a generation (the issue's report: once in about ten runs an agent stayed up
after one SIGTERM). The default run tries each phase and signal once; `make test-slow` ten times each."""
from __future__ import annotations

import random
import signal
import time

import pytest
import rclpy

from tests.faults.test_node_faults import Node, Probe

EXIT_WITHIN_S = 5.0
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


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("phase", ["loading", "idle", "generating"])
def test_one_signal_stops_the_agent_node_in_every_phase(home, phase, sig):
    signal_in_phase(home, phase, sig, 0)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("phase", ["loading", "idle", "generating"])
def test_one_signal_stops_the_agent_node_in_every_phase_ten_times(home, phase, sig):
    for attempt in range(1, 11):
        signal_in_phase(home, phase, sig, attempt)
