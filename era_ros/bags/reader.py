"""Reading recorded bags back as episodes: what datasets, replay and `era bag info` build on.

A bag holds the raw CDR of the contract's topics (any namespace). Messages are decoded with rclpy's own
deserializer into the message classes, then into the era_ros dataclasses, and grouped by episode id:
turn t of an episode is observation t, sim state t, the action that answered it, reward t, and the
feedback carried by observation t+1. A bag that cannot be read raises BagError naming the file; the
multi-bag readers report it and go on with the other bags.
"""
from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader

from era_ros.contract import convert, topics
from era_ros.bags.typestore import typestore
from era_ros.contract.messages import AgentAction, Observation, Reward, SimState, TaskInfo


class BagError(RuntimeError):
    """A bag that is missing, truncated or corrupt; the message names the file."""


def unfinished(path: Path) -> bool:
    """A bag folder with storage files but no metadata.yaml: its recorder never closed it."""
    if not path.is_dir() or (path / "metadata.yaml").exists():
        return False
    return any(path.glob("*.mcap")) or any(path.glob("*.db3"))


@dataclass
class RecordedTurn:
    observation: Observation
    state: SimState | None
    action: AgentAction | None
    reward: Reward | None
    feedback: str            # the environment's answer to this turn's action ("" if the episode ended before)
    carried_out: bool = False  # the environment executed this turn's action (the next observation says so)


@dataclass
class Episode:
    episode_id: str
    namespace: str
    bag: str
    task: TaskInfo | None = None
    observations: dict[int, Observation] = field(default_factory=dict)
    states: dict[int, SimState] = field(default_factory=dict)
    actions: dict[int, AgentAction] = field(default_factory=dict)
    rewards: dict[int, Reward] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return any(o.success for o in self.observations.values())

    @property
    def complete(self) -> bool:
        """Recorded from reset to a done observation with no turn missing."""
        steps = sorted(self.observations)
        return bool(steps) and steps == list(range(len(steps))) and self.observations[steps[-1]].done

    def turns(self) -> list[RecordedTurn]:
        """The answered turns, in order (the final, done observation has no action)."""
        out = []
        for step in sorted(self.observations):
            obs = self.observations[step]
            if obs.done:
                break
            nxt = self.observations.get(step + 1)
            out.append(RecordedTurn(obs, self.states.get(step), self.actions.get(step), self.rewards.get(step),
                                    nxt.feedback if nxt else "", bool(nxt and nxt.last_action_valid)))
        return out


_DECODERS = {
    topics.OBSERVATION: convert.msg_to_observation,
    topics.TASK_INFO: convert.msg_to_task_info,
    topics.SIM_STATE: convert.msg_to_sim_state,
    topics.ACTION: convert.msg_to_action,
    topics.REWARD: convert.msg_to_reward,
}


def split_topic(name: str) -> tuple[str, str]:
    """'/env0/observation' -> ('/env0', 'observation'); 'camera/image_raw' keeps its two parts."""
    for base in sorted(topics.message_types(), key=len, reverse=True):
        if name == "/" + base or name.endswith("/" + base):
            return name[: len(name) - len(base) - 1] or "/", base
    return "", name


def read_bag(path: str | Path) -> list[Episode]:
    """Every episode of one bag (messages of other topics are skipped)."""
    path = Path(path)
    if unfinished(path):
        raise BagError(f"{path} is an unfinished bag (no metadata.yaml: its recorder was stopped without "
                       f"closing it); `era bag recover {path}` rewrites what it holds into a readable bag")
    classes = topics.message_types()
    episodes: dict[tuple[str, str], Episode] = {}
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            conns = [c for c in reader.connections if split_topic(c.topic)[1] in _DECODERS]
            for conn, _, raw in reader.messages(connections=conns):
                namespace, base = split_topic(conn.topic)
                value = _DECODERS[base](deserialize_message(bytes(raw), classes[base]))
                key = (namespace, value.episode_id)
                ep = episodes.setdefault(key, Episode(value.episode_id, namespace, str(path)))
                if base == topics.TASK_INFO:
                    ep.task = value
                else:
                    store = {topics.OBSERVATION: ep.observations, topics.SIM_STATE: ep.states,
                             topics.ACTION: ep.actions, topics.REWARD: ep.rewards}[base]
                    store.setdefault(value.step, value)   # the first answer to a turn is the one executed
    except Exception as exc:  # rosbags raises several types for truncated or corrupt files
        raise BagError(f"cannot read bag {path}: {type(exc).__name__}: {exc}") from exc
    return list(episodes.values())


def read_bags(paths: Iterable[str | Path], errors: list[str] | None = None) -> Iterator[Episode]:
    """Episodes of many bags; an unreadable bag is reported (to `errors`, else stderr) and skipped."""
    for path in paths:
        try:
            yield from read_bag(path)
        except BagError as exc:
            if errors is None:
                print(f"warning: {exc}", file=sys.stderr)
            else:
                errors.append(str(exc))


def find_bags(root: str | Path) -> list[Path]:
    """Bag folders under root, or root itself if it is one: those with a metadata.yaml, and unfinished ones
    (storage files without it), which the reader then names instead of passing over in silence."""
    root = Path(root)
    if (root / "metadata.yaml").exists() or unfinished(root):
        return [root]
    storage = [p.parent for pattern in ("*.mcap", "*.db3") for p in root.rglob(pattern) if unfinished(p.parent)]
    return sorted({p.parent for p in root.rglob("metadata.yaml")} | set(storage))
