"""The claim the demo makes, at test scale: EPL from a recorded bag makes the agent succeed. The xs tiny
model is fitted to the two low/base demonstrations of the sample bag, then run as the agent node through
the graph on those same training episodes, beside the untrained model. About 2.5 min on 2 cores; kept in
the default run because it is the one test of the whole chain bag -> EPL -> agent node -> success."""
from pathlib import Path

from agent_node.tiny_model import init_tiny_model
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
                             micro_batch_size=10, max_steps=300, save_interval=0, progress=False), {RAW: samples})
    assert result.final_loss < 0.01 * result.first_loss

    runs = {name: evaluate(str(path), "low", ["base"], 2, 112, namespace=f"/test_fit_{name}", split="train",
                           progress=lambda _: None, workdir=tmp_path / name)["subsets"]["base"]
            for name, path in (("trained", tmp_path / "epl"), ("untrained", model0))}
    assert runs["untrained"]["success"] == 0
    assert runs["trained"]["success"] == 2, runs
