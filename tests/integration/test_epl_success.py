"""The claim the demo makes, at test scale: EPL from a recorded bag makes the agent succeed. The xs tiny
model is fitted to the two low/base demonstrations of the sample bag, then run as the agent node through
the evaluation harness on those same training episodes, beside the untrained model. Kept in the default
run because it is the one test of the whole chain bag -> EPL -> agent node -> success; the harness's own
claims ride on it: two graphs score each episode as one does, and garbage output scores nothing, is
penalised every turn and is told why."""
import json
from pathlib import Path

from agent_node.tiny_model import init_tiny_model
from era_ros.agent_framework.response import ParseError
from trainer.datasets import build_prior, load_episodes
from trainer.epl import EPLConfig, train
from trainer.evaluate import evaluate
from trainer.sample import RAW

ROOT = Path(__file__).resolve().parents[2]


def test_epl_model_succeeds_on_its_demonstrations_where_untrained_fails(tmp_path):
    episodes = [e for e in load_episodes([ROOT / "bags" / "sample_low"]) if e.episode_id.startswith("low-base-")]
    assert [e.episode_id.split("-")[3] for e in episodes] == ["0", "1"]  # training episodes 0 and 1
    samples = build_prior(RAW, episodes)
    model0 = init_tiny_model(tmp_path / "init", size="xs", image_size=112, seed=0)
    result = train(EPLConfig(model=str(model0), out=str(tmp_path / "epl"), curriculum=RAW, lr=3e-3, batch_size=10,
                             micro_batch_size=10, max_steps=200, save_interval=0, progress=False), {RAW: samples})
    assert result.final_loss < 0.01 * result.first_loss

    def run(name, path, namespaces=1, **kw):
        out = tmp_path / f"{name}_{namespaces}"
        result = evaluate(str(path), "low", ["base"], 2, 112, namespace=f"/test_fit_{name}_{namespaces}",
                          split="train", namespaces=namespaces, progress=lambda _: None, workdir=out, out=out, **kw)
        return result["subsets"]["base"], [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]

    trained, trained_episodes = run("trained", tmp_path / "epl")
    assert trained["success"] == 2, trained
    assert trained["unparsable_rate"] == 0 and trained["input_tokens"] > 0

    # Greedy decoding, the same episodes over two graphs: every per-episode figure as with one graph.
    _, spread = run("trained", tmp_path / "epl", namespaces=2)
    figures = ("success", "steps", "rewards", "invalid", "unparsable", "prompt_tokens", "feedback", "progress")
    assert [{k: e[k] for k in figures} for e in spread] == [{k: e[k] for k in figures} for e in trained_episodes]

    # The untrained model fails the same episodes, and its garbage breaks nothing: sampling every token at
    # T = 1 it never forms an action (one run for both claims; its greedy output would only run longer).
    untrained, episodes = run("untrained", model0, max_new_tokens=32, agent_params={"sampling.temperature": 1.0})
    assert untrained["success"] == 0 and untrained["unparsable_rate"] == 1.0 and untrained["invalid_rate"] == 1.0
    assert all(e["steps"] == 15 and len(e["prompt_tokens"]) == 15 for e in episodes)   # ran to the step limit
    # every turn was answered, penalised, and told why its output was unusable
    assert all(len(e["rewards"]) == 15 and max(e["rewards"]) < 0 for e in episodes)
    assert all("could not be parsed" in f and any(p.value in f for p in ParseError)
               for e in episodes for f in e["feedback"])
