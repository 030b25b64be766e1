"""Demonstrations for EPL: the scripted expert's episodes through the real graph, recorded to one bag.

The simulator with its expert and the reward node run through `era launch`, and `era record` on the same
namespace; every observation, action, sim state and reward of every turn lands in the bag exactly as DDS
delivered it. Episode boundaries are recoverable from the episode ids (era_ros.bags.reader groups by
them). ``resets_only`` records just the scene of each reset, without the expert: many fresh scenes for
the grounding priors, cheaply.
"""
from __future__ import annotations

import time
from pathlib import Path

from era_ros.bags.recording import expected_counts, recording, wait_for_recorder
from era_ros.contract.subsets import check_episodes
from era_ros.errors import RunStopped
from era_ros.graph.episode_client import subset_summary
from era_ros.graph.node_list import environment_nodes
from era_ros.graph.runner import running_graph
from era_ros.report import progress


def collect(suite: str, subsets: list[str], episodes: int, split: str, out: Path, image_size: int,
            namespace: str = "/collect", storage: str = "mcap", first_index: int = 0, progress=progress,
            resets_only: bool = False, mistake_rate: float = 0.0) -> dict:
    """Expert episodes (with refused mistakes and their repair at ``mistake_rate``), or with
    ``resets_only`` just the first observation and sim state of each episode (a fresh scene and its object
    table, no expert): the pool of the low-level grounding priors. A recorder or node that dies stops the
    run with a RunStopped naming it, the episodes already recorded and the bag to recover; a bag that lacks
    messages the run saw is a RecorderError naming the topic."""
    check_episodes(subsets, first_index, episodes, split)
    # nothing is acted on or rewarded when the scenes are only reset
    nodes = environment_nodes(suite, image_size, "caller" if resets_only else "expert", reward=not resets_only,
                              sim_params={"mistake_rate": mistake_rate} if mistake_rate else None)
    played: list[tuple[int, bool]] = []   # (steps, acted on) of every episode the client saw end

    try:
        with recording(out, namespace, storage) as rec, \
                running_graph(nodes, namespace, driver_only=resets_only) as client:
            client.watchers.append(rec.check)
            wait_for_recorder(client, rec)
            if resets_only:
                for subset in subsets:
                    for index in range(first_index, first_index + episodes):
                        client.reset(subset, index, split)
                        played.append((0, False))
                        if len(played) % 100 == 0:
                            progress(f"[collect] {suite}: {len(played)} scenes")
            else:
                def on_episode(r) -> None:
                    played.append((r.steps, True))
                    progress(f"[collect] {suite}/{r.subset}/{split}/{r.index}: success={r.success} steps={r.steps}")

                results = client.run_episodes(subsets, episodes, split, first_index, on_episode=on_episode)
            time.sleep(1.0)  # the last rewards (or the last scene) reach the recorder too
    except RunStopped as exc:
        first, _, rest = str(exc).partition("\n")
        kept = ("the recorder's last flush period (1 s) may be lost" if "era bag recover" in first
                else f"the bag {out} holds them")
        raise type(exc)(f"{first}; {len(played)} episode(s) played before it ({kept})"
                        + (f"\n{rest}" if rest else "")) from exc
    rec.check_counts(expected_counts(played))
    if resets_only:
        return {"bag": str(out), "suite": suite, "split": split, "scenes": len(played)}
    return {"bag": str(out), "suite": suite, "split": split, "subsets": subset_summary(results)}
