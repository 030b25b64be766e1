"""`era collect`: fresh scenes (`--resets-only`) and expert demonstrations through the graph, recorded and
turned into priors; and a recorder or node that dies mid-collection stops it with one clear line."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from era_ros.bags.recover import recover
from trainer.epl.demonstrations import collect
from trainer.epl.datasets import build_prior, load_episodes
from trainer.epl.sample import ENV_ANCHORED


def test_reset_scenes_are_recorded_and_become_grounding_samples(tmp_path):
    result = collect("low", ["base", "spatial"], 2, "train", tmp_path / "scenes", 64, namespace="/collect_scenes",
                     progress=lambda _: None, resets_only=True)
    assert result["scenes"] == 4
    episodes = load_episodes([tmp_path / "scenes"])
    assert sorted((ep.task.subset, ep.task.index) for ep in episodes) == [("base", 0), ("base", 1), ("spatial", 0),
                                                                         ("spatial", 1)]
    for ep in episodes:
        assert list(ep.observations) == [0] and list(ep.states) == [0] and not ep.actions
        assert ep.states[0].objects_left_to_right
    samples = build_prior(ENV_ANCHORED, episodes)
    assert {s.episode_id for s in samples} == {ep.episode_id for ep in episodes}
    frames = {ep.episode_id: ep.observations[0].image for ep in episodes}
    assert all(np.array_equal(s.image, frames[s.episode_id]) and s.step == 0 for s in samples)


def test_a_perturbed_experts_mistakes_are_history_and_its_repairs_are_targets(tmp_path):
    from era_ros.agent_framework.response import parse_response
    from sim_node.expert_node import REPLAN
    from trainer.epl.sample import RAW

    result = collect("high", ["base"], 3, "train", tmp_path / "demos", 32, namespace="/collect_mistakes",
                     progress=lambda _: None, mistake_rate=0.5)
    assert result["subsets"]["base"]["success"] == 3
    episodes = load_episodes([tmp_path / "demos"])
    refused = [(ep, t) for ep in episodes for t in ep.turns() if not t.carried_out]
    assert refused
    targets = {(s.episode_id, s.step): s for s in build_prior(RAW, episodes)}
    for ep, turn in refused:
        assert (ep.episode_id, turn.observation.step) not in targets
        repair = targets[ep.episode_id, turn.observation.step + 1]
        thought = parse_response(repair.response, "high", ep.task.skills).thought
        reason = ep.observations[turn.observation.step + 1].feedback.removeprefix("Last action is invalid.").strip()
        assert thought.startswith(REPLAN) and f"was invalid: {reason}" in thought


@pytest.mark.parametrize("victim, pattern, says", [
    ("recorder", "era_ros.cli record", "the recorder of {ns} died (SIGKILL); the bag so far: era bag recover"),
    pytest.param("reward_node", "reward_node import main", "node 'reward_node' failed with exit code -9",
                 marks=pytest.mark.slow),   # the launcher's watch: also tests/faults/test_node_faults.py's sim node
])
def test_a_part_killed_mid_collection_stops_it_at_once_in_one_line_and_the_episodes_are_kept(tmp_path, victim,
                                                                                              pattern, says):
    """The recorder (or the reward node) SIGKILLed after three of forty episodes: `era collect` stops within
    seconds, says which part died and where the bag is, exit code 1, no traceback; nothing already on disk is
    lost. (A loaded recorder can lag episodes behind the graph, so the recorder is killed only once its bag,
    read as `era bag recover` reads it, holds three complete episodes.)"""
    ns, bag = f"/collect_kill_{victim}", tmp_path / "bag"
    proc = subprocess.Popen([str(Path(sys.executable).with_name("era")), "collect", "--suite", "low", "--subsets",
                             "base", "--episodes", "40", "--image-size", "32", "--namespace", ns, "-o", str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    done = 0
    for line in proc.stdout:
        done += line.startswith("[collect]")
        if done == 3:
            break
    on_disk = 3
    if victim == "recorder":
        on_disk = 0
        for attempt in range(60):
            snapshot = tmp_path / f"snapshot{attempt}"
            shutil.copytree(bag, snapshot / "copy")
            recover(snapshot / "copy", snapshot / "recovered")
            on_disk = sum(e.complete for e in load_episodes([snapshot / "recovered"]))
            if on_disk >= 3:
                break
    (pid,) = [int(p) for p in subprocess.run(["pgrep", "-f", f"{pattern}.*{ns}"], capture_output=True,
                                             text=True).stdout.split()]
    os.kill(pid, signal.SIGKILL)
    killed = time.monotonic()
    _, err = proc.communicate(timeout=120)
    stopped = time.monotonic() - killed
    assert proc.returncode == 1 and stopped < 15 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("era collect: error: ") and says.format(ns=ns) in last, err
    if victim == "recorder":
        out = subprocess.run([str(Path(sys.executable).with_name("era")), "bag", "recover", str(bag)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        bag = tmp_path / "bag_recovered"
    kept = [e for e in load_episodes([bag]) if e.complete]
    assert on_disk >= 3 and len(kept) >= on_disk   # the kill loses nothing that was on disk
    print(f"[fault] collect: {victim} killed after 3 episodes; stopped {stopped:.1f} s later; {len(kept)} complete "
          f"episodes kept; {err.strip().splitlines()[-1][:160]}")
