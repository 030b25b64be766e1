"""Does a high-level model copy the right skill id into its action? Teacher-forced, turn by turn.

For every turn of the expert episodes in BAG (usually held-out evaluation episodes, collected with
`era collect --split eval`), the model is given the agent's prompt and the expert's own trajectory-augmented
thought up to `<|action_start|>[`, and its most likely next token is compared with the expert's id. That
separates the copy from everything before it: a greedy episode fails at its first wrong id, and the
history it then builds is one the model never saw.

    .venv/bin/python experiments/id_accuracy.py BAG MODEL [MODEL ...] [--skill-list named]

Prints, per model: ids right on first turns and on later turns, and how many of the wrong ones still name
a skill of the same verb (the right part of the list, the wrong entry). With `--skill-list named` (the list
writes each id after its name and the thought's plan quotes it: era_ros.agent_framework.prompts) the action
only copies the id its thought just quoted, so the id asked for is the quote's, "(id N)" in the plan's first
step: the one place the id is read off the list.
"""
from __future__ import annotations

import argparse

import torch

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt
from era_ros.agent_framework.response import ACTION_START
from era_ros.contract.action_space import parse_skill_name
from trainer.epl.datasets import build_prior, load_episodes, pool_config
from trainer.epl.sample import TRAJ_AUG
from trainer.run.processes import native_bf16


def cut(response: str, named: bool) -> tuple[str, int]:
    """The response up to where the id is written, and that id."""
    marker = " (id " if named else ACTION_START + "["
    head, _, tail = response.partition(marker)
    return head + marker, int(tail.split(")" if named else ",")[0])


def main(bag: str, models: list[str], skill_list: str = "paper", limit: int = 0) -> None:
    episodes = load_episodes([bag])[:limit or None]
    samples = build_prior(TRAJ_AUG, episodes, config=pool_config(skill_list=skill_list))
    skills = {ep.episode_id: {k.id: k.name for k in ep.task.skills} for ep in episodes}
    print(f"{len(samples)} turns of {len(episodes)} episodes in {bag}")
    for model in models:
        policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
        tok = policy.tokenizer
        counts = {"first": [0, 0], "later": [0, 0]}
        same_verb = wrong = 0
        for s in samples:
            head, truth = cut(s.response, skill_list == "named")
            # the id may be several tokens (SmolLM2 writes one digit a token): all of them must be the argmax
            head_ids, id_ids = tok.encode(head, add_special_tokens=False), tok.encode(str(truth), add_special_tokens=False)
            inputs = policy.build_inputs(Prompt(s.system, s.user, s.image), head_ids + id_ids)
            with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=native_bf16("cpu")):
                logits = policy.model(**inputs, use_cache=False, logits_to_keep=len(id_ids) + 1).logits[0, :-1]
            guess = tok.decode(logits.argmax(-1).tolist()).strip()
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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag")
    parser.add_argument("models", nargs="+")
    parser.add_argument("--skill-list", choices=("paper", "named"), default="paper")
    parser.add_argument("--episodes", type=int, default=0, help="only the bag's first N episodes (0: all)")
    args = parser.parse_args()
    main(args.bag, args.models, args.skill_list, args.episodes)
