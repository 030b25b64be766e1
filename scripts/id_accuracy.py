"""Does a high-level model copy the right skill id into its action? Teacher-forced, turn by turn.

For every turn of the expert episodes in BAG (usually held-out evaluation episodes, collected with
`era collect --split eval`), the model is given the agent's prompt and the expert's own trajectory-augmented
thought up to `<|action_start|>[`, and its most likely next token is compared with the expert's id. That
separates the copy from everything before it: a greedy episode fails at its first wrong id, and the
history it then builds is one the model never saw.

    .venv/bin/python scripts/id_accuracy.py BAG MODEL [MODEL ...]

Prints, per model: ids right on first turns and on later turns, and how many of the wrong ones still name
a skill of the same verb (the right part of the list, the wrong entry).
"""
from __future__ import annotations

import sys

import torch

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt
from era_ros.agent_framework.response import ACTION_START
from era_ros.contract.action_space import parse_skill_name
from trainer.datasets import build_prior, load_episodes
from trainer.sample import TRAJ_AUG


def main(bag: str, models: list[str]) -> None:
    episodes = load_episodes([bag])
    samples = build_prior(TRAJ_AUG, episodes)
    skills = {ep.episode_id: {k.id: k.name for k in ep.task.skills} for ep in episodes}
    print(f"{len(samples)} turns of {len(episodes)} episodes in {bag}")
    for model in models:
        policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
        tok = policy.tokenizer
        counts = {"first": [0, 0], "later": [0, 0]}
        same_verb = wrong = 0
        for s in samples:
            head, _, tail = s.response.partition(ACTION_START + "[")
            truth = int(tail.split(",")[0])
            prefix = tok.encode(head + ACTION_START + "[", add_special_tokens=False)
            inputs = policy.build_inputs(Prompt(s.system, s.user, s.image), prefix)
            with torch.no_grad():
                logits = policy.model(**inputs, use_cache=False).logits[0, -1]
            guess = tok.decode([int(logits.argmax())]).strip()
            row = counts["first" if s.step == 0 else "later"]
            row[1] += 1
            if guess == str(truth):
                row[0] += 1
                continue
            wrong += 1
            names = skills[s.episode_id]
            if guess.isdigit() and int(guess) in names:
                same_verb += parse_skill_name(names[int(guess)])[0] == parse_skill_name(names[truth])[0]
        print(f"{model}: first turns {counts['first'][0]}/{counts['first'][1]}, later turns "
              f"{counts['later'][0]}/{counts['later'][1]}; of {wrong} wrong ids, {same_verb} name a skill of the "
              f"same verb", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
