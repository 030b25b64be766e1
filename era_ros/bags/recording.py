"""Recording a running graph from the program that drives it: `era record` of one namespace's turn topics
in a process of its own, for `era collect`, `era eval --record` and PPO's rollouts alike.

camera/image_raw and objects repeat what the observation carries, so they are not recorded (half the bag
size). Three things keep a bag from silently missing messages:
- readiness: the recorder is ready once each of its subscriptions has matched every writer of that topic
  the driving program sees (the recorder's `recorder/status`). Seeing the recorder's subscription is not
  enough: a writer matched late hands over only its durable history, and a volatile topic's messages
  before the match are gone;
- a watch: a recorder that dies stops the run within a second, naming the bag to recover, instead of the
  run going on with nothing recording it;
- the count: at the end the recorder's per-topic counts are compared with what the run saw; a shortfall
  is an error naming the topic.
"""
from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from era_ros.bags.recorder import STATUS, STATUS_QOS
from era_ros.contract import topics
from era_ros.errors import RunStopped

RECORDED = [topics.OBSERVATION, topics.TASK_INFO, topics.SIM_STATE, topics.ACTION, topics.REWARD]


class RecorderError(RunStopped):
    """The recorder died, failed, or its bag lacks messages the run saw."""


class Recording:
    """A recorder process writing ``bag``: watched while the run goes on, and its counts read at the end."""

    def __init__(self, bag: Path, namespace: str, storage: str):
        self.bag, self.namespace = bag, namespace
        self.log = bag.parent / f"{bag.name}.recorder.log"
        bag.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log, "w") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "record", "-o", str(bag),
                                          "--namespace", namespace, "--storage", storage, "--topics", *RECORDED,
                                          "--json"], stdout=log, stderr=subprocess.STDOUT, text=True)
        self.counts: dict[str, int] = {}   # messages written per recorded topic (relative name), once stopped

    def check(self) -> None:
        """Raise RecorderError if the recorder is no longer running."""
        if self.proc.poll() is not None:
            raise RecorderError(self.death())

    def death(self) -> str:
        code = self.proc.returncode
        how = signal.Signals(-code).name if code < 0 else f"exit code {code}"
        return (f"the recorder of {self.namespace} died ({how}); the bag so far: era bag recover {self.bag} "
                f"(its log: {self.log})")

    def stop(self) -> None:
        """SIGINT the recorder if it still runs (it closes the bag) and read its per-topic counts."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        lines = self.log.read_text().splitlines()
        if self.proc.returncode == 0 and lines and lines[-1].startswith("{"):
            self.counts = {name.removeprefix(self.namespace.rstrip("/") + "/"): n
                           for name, n in json.loads(lines[-1])["messages"].items()}

    def check_counts(self, expected: dict[str, int]) -> None:
        """Raise RecorderError naming every topic whose bag holds fewer messages than ``expected``."""
        short = {t: (self.counts.get(t, 0), n) for t, n in expected.items() if self.counts.get(t, 0) < n}
        if short:
            missing = ", ".join(f"{got} of {n} {t}" for t, (got, n) in short.items())
            raise RecorderError(f"the bag {self.bag} holds only {missing} messages the run saw: the recorder of "
                                f"{self.namespace} missed some")


def expected_counts(episodes: list[tuple[int, bool]]) -> dict[str, int]:
    """What a bag of these episodes must hold, each episode as (steps, acted on): a reset observation, sim
    state and task info, and per step an observation, a sim state, an action and a reward."""
    steps = sum(n for n, _ in episodes)
    acted = sum(n for n, on in episodes if on)
    return {topics.OBSERVATION: len(episodes) + steps, topics.SIM_STATE: len(episodes) + steps,
            topics.TASK_INFO: len(episodes), topics.ACTION: acted, topics.REWARD: acted}


@contextlib.contextmanager
def recording(out: Path, namespace: str, storage: str = "mcap"):
    """The recorder of ``namespace`` writing the bag ``out`` while the body runs, stopped with SIGINT on exit.
    Yields the Recording; a recorder that died or failed is raised as RecorderError on exit."""
    rec = Recording(Path(out), namespace, storage)
    try:
        yield rec
    except BaseException:
        rec.stop()
        raise
    died = rec.proc.poll() is not None
    rec.stop()
    if died:
        raise RecorderError(rec.death())
    if rec.proc.returncode != 0:
        tail = rec.log.read_text().strip().splitlines()[-1:] or ["(no output)"]
        raise RecorderError(f"the recorder of {namespace} failed (exit code {rec.proc.returncode}): {tail[0]}; "
                            f"its log: {rec.log}")


def wait_for_recorder(client, rec: Recording | None = None, timeout: float = 60.0) -> None:
    """Block until the recorder of the client's namespace has matched every writer of every recorded topic
    that the client's own graph shows (``rec``, when the caller started it, is watched meanwhile)."""
    from diagnostic_msgs.msg import DiagnosticArray

    matched: dict[str, int] = {}

    def on_status(msg) -> None:
        matched.update({kv.key: int(kv.value) for s in msg.status for kv in s.values})

    status = client.node.create_subscription(DiagnosticArray, topics.join(client.namespace, STATUS), on_status,
                                             STATUS_QOS)
    names = [topics.join(client.namespace, t) for t in RECORDED]
    deadline = time.monotonic() + timeout
    try:
        while True:
            if rec is not None:
                rec.check()
            behind = [n for n in names if matched.get(n, -1) < client.node.count_publishers(n)
                      or not any(i.node_name == "recorder" for i in client.node.get_subscriptions_info_by_topic(n))]
            if not behind:
                return
            if time.monotonic() > deadline:
                raise RecorderError(f"the recorder of {client.namespace} has not matched every writer of "
                                    f"{', '.join(behind)} within {timeout:.0f} s (matched: {matched})")
            time.sleep(0.05)
    finally:
        client.node.destroy_subscription(status)
