"""One PPO update (actor and critic) on a fixed batch of four turns, this process taking its share of it
under torchrun; rank 0 writes the weights after the step. test_ppo_data_parallel runs it with one process
and with two and compares."""
import sys

import numpy as np
import torch
from safetensors.torch import save_file

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt, SamplingOptions
from trainer.rl.critic import Critic
from trainer.run.processes import init_processes
from trainer.rl.config import PPOConfig
from trainer.rl.ppo import Experience, update_actor, update_critic


def main(model_dir: str, out: str, token_mean: bool) -> None:
    procs = init_processes(num_threads=1)
    actor = HFPolicy(HFPolicyConfig(model=model_dir, device="cpu"))
    critic = Critic(model_dir)
    prompts = [Prompt("You are a robot.", f"Turn {i}: put the red cube on the blue one.",
                      np.full((56, 56, 3), 50 * i, np.uint8)) for i in range(4)]
    generations = actor.generate_batch(prompts, SamplingOptions(max_new_tokens=6, temperature=1.0, seed=0))
    batch = []
    for i, (prompt, g, adv) in enumerate(zip(prompts, generations, (1.0, -0.5, 2.0, -1.5))):
        batch.append(Experience(prompt, g.token_ids, torch.tensor(g.logprobs), torch.full((len(g.token_ids),), adv),
                                torch.tensor([0.1 * i]), torch.tensor([adv + 0.1 * i])))
    cfg = PPOConfig(token_mean=token_mean)
    actor.model.train()
    # Plain SGD with lr 1: the step is the (clipped) gradient itself, which is what must agree; AdamW's
    # normalisation would magnify float summation-order noise in near-zero gradient entries.
    actor_opt = torch.optim.SGD([p for p in actor.model.parameters() if p.requires_grad], lr=1.0)
    critic_opt = torch.optim.SGD([p for p in critic.parameters() if p.requires_grad], lr=1.0)
    before = [p.detach().clone() for p in actor.model.parameters()]
    mine = batch[procs.rank::procs.world]
    metrics = update_actor(actor, None, actor_opt, mine, cfg, procs)
    metrics["value_loss"] = update_critic(critic, critic_opt, mine, cfg, procs)
    if procs.main:
        weights = {f"actor.{k}": v.detach().clone().contiguous() for k, v in actor.model.state_dict().items()}
        weights.update({f"critic.{k}": v.detach().clone().contiguous() for k, v in critic.state_dict().items()
                        if not k.startswith("backbone.")})
        weights.update({f"critic.backbone.{k}": v.detach().clone().contiguous()
                        for k, v in critic.backbone.model.state_dict().items()})
        weights["metrics"] = torch.tensor([metrics[k] for k in sorted(metrics)], dtype=torch.float64)
        weights["actor_moved"] = torch.tensor([not torch.equal(a, b) for a, b in zip(before, actor.model.parameters())])
        save_file(weights, out)
    procs.finish()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3] == "token_mean")
