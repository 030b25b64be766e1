"""The claim the demo makes, at test scale: EPL from a recorded bag makes the agent succeed. The xs tiny
model is fitted to the first low/base demonstration of the sample bag, then run as the agent node through
the evaluation harness on the first two training episodes; over two graphs it scores each episode as over
one. This chain (bag -> EPL -> agent node -> success) is slow, about two minutes on 2 cores, so it runs with
`make test-slow` and `make demo`; the default run keeps the harness's garbage claim, which needs no fit
(docs/decisions.md, "The default suite's budget")."""
import json
from pathlib import Path

import pytest

from agent_node.tiny_model import init_tiny_model
from era_ros.agent_framework.response import ParseError
from trainer.epl.datasets import build_prior, load_episodes
from trainer.epl.config import EPLConfig
from trainer.epl.sft import train
from trainer.evaluation.harness import evaluate
from trainer.pipeline.stages import response_limit
from trainer.epl.sample import RAW

ROOT = Path(__file__).resolve().parents[2]


def run(tmp_path, name, model, namespaces=1, **kw):
    """Episodes 0 and 1 of the demonstrated layouts through the harness: the summary and the episode lines."""
    out = tmp_path / f"{name}_{namespaces}"
    result = evaluate(str(model), "low", ["base"], 2, 112, namespace=f"/test_fit_{name}_{namespaces}",
                      split="train", namespaces=namespaces, progress=lambda _: None, workdir=out, out=out, **kw)
    return result["subsets"]["base"], [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_garbage_output_scores_nothing_and_every_turn_is_penalised_and_told_why(tmp_path):
    # The untrained model sampling every token at T = 1 never forms an action (its greedy output would only
    # run longer); the harness runs both episodes to the step limit without a crash.
    model0 = init_tiny_model(tmp_path / "init", size="xs", image_size=112, seed=0)
    untrained, episodes = run(tmp_path, "untrained", model0, max_new_tokens=32,
                              agent_params={"sampling.temperature": 1.0})
    assert untrained["success"] == 0 and untrained["unparsable_rate"] == 1.0 and untrained["invalid_rate"] == 1.0
    assert all(e["steps"] == 15 and len(e["prompt_tokens"]) == 15 for e in episodes)   # ran to the step limit
    assert all(len(e["rewards"]) == 15 and max(e["rewards"]) < 0 for e in episodes)
    assert all("could not be parsed" in f and any(p.value in f for p in ParseError)
               for e in episodes for f in e["feedback"])


@pytest.mark.slow
def test_epl_model_succeeds_on_its_demonstration_and_two_graphs_score_it_as_one(tmp_path):
    episodes = [e for e in load_episodes([ROOT / "bags" / "sample_low"]) if e.episode_id.startswith("low-base-")]
    assert [e.episode_id.split("-")[3] for e in episodes] == ["0", "1"]  # training episodes 0 and 1
    # one demonstration: 200 steps solve it, 120 do not (docs/results.md, "The test suite")
    samples = build_prior(RAW, episodes[:1])
    model0 = init_tiny_model(tmp_path / "init", size="xs", image_size=112, seed=0)
    result = train(EPLConfig(model=str(model0), out=str(tmp_path / "epl"), curriculum=RAW, lr=3e-3,
                             batch_size=len(samples), micro_batch_size=len(samples), max_steps=200, save_interval=0,
                             progress=False), {RAW: samples})
    assert result.final_loss < 0.01 * result.first_loss
    limit = response_limit(model0, {RAW: samples})   # the demo's: the longest demonstrated response + 25 %

    _, trained = run(tmp_path, "trained", tmp_path / "epl", max_new_tokens=limit)
    demonstrated = trained[0]
    assert demonstrated["success"] and demonstrated["unparsable"] == 0 and demonstrated["prompt_tokens"][0] > 0

    # Greedy decoding, the same episodes over two graphs: every per-episode figure as with one graph.
    _, spread = run(tmp_path, "trained", tmp_path / "epl", namespaces=2, max_new_tokens=limit)
    figures = ("success", "steps", "rewards", "invalid", "unparsable", "prompt_tokens", "feedback", "progress")
    assert [{k: e[k] for k in figures} for e in spread] == [{k: e[k] for k in figures} for e in trained]
