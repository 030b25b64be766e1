"""Does a high-level model read its instruction? Greedy first turns of recorded expert episodes.

For the first turn of each episode in BAG (usually held-out evaluation episodes, collected with
`era collect --split eval`), the model answers the agent's own prompt greedily. Two counts per model:
whether its thought quotes this episode's instruction ("This is the first step of the task: <instruction>",
the trajectory-augmented format), and whether its action is the expert's. A model that writes an
instruction remembered from training instead fails both, whatever it has learnt about ids.

    .venv/bin/python experiments/first_turn_probe.py BAG MODEL [MODEL ...] [--episodes 20] [--skill-list named]

`--skill-list named` builds the prompts with the named skill list (docs/epl.md), for a model trained on it.
"""
from __future__ import annotations

import argparse

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt, SamplingOptions
from era_ros.agent_framework.response import parse_response
from trainer.epl.datasets import build_prior, load_episodes, pool_config
from trainer.epl.sample import TRAJ_AUG


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", help="a bag of high-level expert episodes")
    p.add_argument("models", nargs="+", help="model folders")
    p.add_argument("--episodes", type=int, default=20, help="first turns to probe")
    p.add_argument("--max-new-tokens", type=int, default=512, help="response limit")
    p.add_argument("--skill-list", choices=("paper", "named"), default="paper", help="how the prompt lists skills")
    p.add_argument("--show", action="store_true", help="print each answer beside the expert's response")
    args = p.parse_args()
    episodes = load_episodes([args.bag])
    tasks = {ep.episode_id: ep.task for ep in episodes}
    samples = build_prior(TRAJ_AUG, episodes, config=pool_config(skill_list=args.skill_list))
    firsts = [s for s in samples if s.step == 0][:args.episodes]
    for model in args.models:
        policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
        quoted = right = 0
        for s in firsts:
            task = tasks[s.episode_id]
            answer = policy.generate(Prompt(s.system, s.user, s.image),
                                     SamplingOptions(max_new_tokens=args.max_new_tokens)).text
            quoted += f"the task: {task.instruction}" in answer
            got, expert = parse_response(answer, "high", task.skills), parse_response(s.response, "high", task.skills)
            right += got.ok and got.skill_id == expert.skill_id
            if args.show:
                print(f"--- {s.episode_id}\nexpert: {s.response}\nmodel:  {answer}\nparsed: {got}", flush=True)
        print(f"{model}: {len(firsts)} first turns; instruction quoted in {quoted}, action = expert's in {right}",
              flush=True)


if __name__ == "__main__":
    main()
