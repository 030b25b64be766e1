"""The PPO loop: which training episodes each iteration plays (fresh blocks, or a fixed training set
cycled), the per-episode log of what each one earned, and updates on the real tiny policy (they move
probability towards the response with the higher advantage; the warm-up, the critic fit, the KL stop and
the layout filter do what their flags say)."""
import dataclasses
import json
import math
import random

import numpy as np
import pytest
import torch

from agent_node.policy import Prompt, SamplingOptions
from era_ros.errors import InputError
from trainer.rl.config import PPOConfig
from trainer.rl.ppo import append_episodes, episode_specs, train, varied_layouts
from trainer.rl.ppo_loss import entropy, policy_loss, value_loss
from trainer.rl.rollout import EpisodeRecord, TurnRecord
from trainer.run.processes import Processes

ONE = Processes(rank=0, world=1, device="cpu", use_cuda=False)


def indices(cfg: PPOConfig, iterations: int, procs: Processes = ONE) -> list[list[int]]:
    return [[s.index for s in episode_specs(cfg, k, procs)] for k in range(iterations)]


def test_every_iteration_takes_fresh_episodes_by_default():
    assert indices(PPOConfig(envs=2, first_index=5), 3) == [[5, 6], [7, 8], [9, 10]]


def test_a_training_set_is_cycled_from_its_first_index():
    cfg = PPOConfig(envs=2, episodes_per_iteration=4, first_index=5, train_episodes=6)
    assert indices(cfg, 3) == [[5, 6, 7, 8], [9, 10, 5, 6], [7, 8, 9, 10]]


def test_processes_split_each_block_and_together_play_all_of_it():
    cfg = PPOConfig(envs=1, train_episodes=3)
    ranks = [indices(cfg, 2, Processes(rank=r, world=2, device="cpu", use_cuda=False)) for r in (0, 1)]
    assert ranks == [[[0], [2]], [[1], [0]]]


def test_subsets_alternate_along_the_block():
    specs = episode_specs(PPOConfig(envs=4, subsets=("base", "spatial")), 0, ONE)
    assert [(s.subset, s.index) for s in specs] == [("base", 0), ("spatial", 1), ("base", 2), ("spatial", 3)]


def played(index: int, rewards: list[tuple[float, float, float]], success: bool) -> EpisodeRecord:
    turns = [TurnRecord(None, [1], [0.0], "", parse_ok=i > 0, reward=sum(r), reward_terms=r)
             for i, r in enumerate(rewards)]
    return EpisodeRecord("/ppo0", f"low-base-train-{index}", "base", index, "train", 0, success=success, turns=turns)


def test_each_rollout_episode_is_a_line_and_a_resumed_iteration_replaces_its_lines(tmp_path):
    log = tmp_path / "episodes.jsonl"
    first = [played(3, [(0.0, 1.0, -0.5), (1.0, 0.0, 0.0)], True), played(4, [(0.0, 0.0, -0.5)], False)]
    append_episodes(log, 0, first)
    append_episodes(log, 1, [played(5, [(0.0, 1.0, 0.0)], False)])
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert [(x["iteration"], x["index"], x["success"], x["turns"], x["parsed_turns"]) for x in lines] == \
        [(0, 3, True, 2, 1), (0, 4, False, 1, 0), (1, 5, False, 1, 0)]
    assert lines[0]["return"] == 1.5 and lines[0]["reward_terms"] == [1.0, 1.0, -0.5]
    append_episodes(log, 1, [played(6, [(0.0, 0.0, 0.0)], False)])   # iteration 1 again, after a resume
    assert [json.loads(line)["index"] for line in log.read_text().splitlines()] == [3, 4, 6]


def test_a_layout_varies_when_its_episodes_earned_different_task_returns():
    """Success and subgoal terms count, the behaviour term does not, and a layout played once is settled."""
    episodes = [played(0, [(0.0, 1.0, -0.5), (1.0, 0.0, 0.0)], True), played(0, [(0.0, 1.0, 0.0)], False),
                played(1, [(0.0, 0.0, -0.5)], False), played(1, [(0.0, 0.0, 0.0)], False),
                played(2, [(1.0, 0.0, 0.0)], True)]
    assert varied_layouts(episodes, ONE) == {("base", 0)}


@pytest.mark.parametrize("train_episodes, per_iteration", [(0, 8), (8, 8)])
def test_drop_settled_is_refused_when_no_layout_is_played_twice(tmp_path, train_episodes, per_iteration):
    cfg = PPOConfig(model=str(tmp_path / "none"), out=str(tmp_path / "run"), drop_settled=True,
                    train_episodes=train_episodes, episodes_per_iteration=per_iteration)
    with pytest.raises(InputError, match="--drop-settled"):
        train(cfg)
    assert not (tmp_path / "run").exists()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from agent_node.tiny_model import init_tiny_model

    return init_tiny_model(tmp_path_factory.mktemp("ppo") / "xs", size="xs", image_size=56, seed=0)


@pytest.fixture(scope="module")
def policy(folder):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    return HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))


def test_a_few_updates_raise_the_high_advantage_response(policy):
    from agent_node.tiny_model import sample_dialogue

    system, user, _ = sample_dialogue(random.Random(3), "low")
    prompt = Prompt(system, user, np.random.default_rng(3).integers(0, 256, (56, 56, 3), dtype=np.uint8))
    options = SamplingOptions(max_new_tokens=12, temperature=1.0)
    good, bad = (policy.generate(prompt, SamplingOptions(**{**options.__dict__, "seed": s})) for s in (1, 2))
    assert good.token_ids != bad.token_ids
    old = [torch.tensor(g.logprobs) for g in (good, bad)]
    adv = [torch.full((len(g.token_ids),), a) for g, a in ((good, 1.0), (bad, -1.0))]
    policy.model.train()
    optimizer = torch.optim.AdamW([p for p in policy.model.parameters() if p.requires_grad], lr=1e-3)

    def scored():
        return [policy.response_logprobs(prompt, g.token_ids, options.temperature) for g in (good, bad)]

    with torch.no_grad():
        before = [lp.sum().item() for lp in scored()]
    for _ in range(4):
        loss, _ = policy_loss(scored(), old, adv)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        after = [lp.sum().item() for lp in scored()]
    policy.model.eval()
    assert after[0] > before[0] and after[1] < before[1], (before, after)


def test_learning_curves_are_drawn(tmp_path):
    from PIL import Image

    from trainer.rl.ppo import plot_curves
    from trainer.run.folder import RunFolder

    rows = [{"iteration": i, "episodes": 2, "success": i / 4, "mean_return": i - 2.0, "policy_loss": 0.1 * i,
             "value_loss": 1.0 / (i + 1)} for i in range(4)]
    plot_curves(RunFolder(tmp_path), rows)
    with Image.open(tmp_path / "curves.png") as img:
        assert img.size == (800, 500)
        colours = img.convert("RGB").getcolors(maxcolors=1 << 20)
    assert len(colours) > 10     # lines, text and grid, not a blank canvas


@pytest.mark.parametrize("target_kl, shift, steps", [(0.0, 0.5, True), (0.05, 0.5, False), (0.5, 0.5, True),
                                                     (1e-6, 0.0, True)])
def test_target_kl_skips_the_actor_step_once_the_policy_has_left_the_rollout_policy(policy, target_kl, shift,
                                                                                    steps):
    """Rollout log-probs ``shift`` nats below the current policy's give an approximate KL of
    (e^shift - 1) - shift (0.149 for 0.5): above the target the actor keeps its weights, at or below it steps."""
    from agent_node.tiny_model import sample_dialogue
    from trainer.run.processes import Processes
    from trainer.rl.config import PPOConfig
    from trainer.rl.ppo import Experience, update_actor

    system, user, _ = sample_dialogue(random.Random(5), "low")
    prompt = Prompt(system, user, np.random.default_rng(5).integers(0, 256, (56, 56, 3), dtype=np.uint8))
    g = policy.generate(prompt, SamplingOptions(max_new_tokens=8, temperature=1.0, seed=4))
    n = len(g.token_ids)
    exp = Experience(prompt, g.token_ids, torch.tensor(g.logprobs) - shift, torch.ones(n), torch.zeros(1),
                     torch.ones(1))
    params = [p for p in policy.model.parameters() if p.requires_grad]
    before = [p.detach().clone() for p in params]
    policy.model.train()
    metrics = update_actor(policy, None, torch.optim.SGD(params, lr=1e-2), [exp],
                           PPOConfig(target_kl=target_kl, temperature=1.0), Processes(0, 1, "cpu", False))
    policy.model.eval()
    moved = any(not torch.equal(a, b) for a, b in zip(before, params))
    with torch.no_grad():
        for p, b in zip(params, before):
            p.copy_(b)                       # the module-wide policy stays as the other tests expect it
    assert metrics["approx_kl"] == pytest.approx(math.expm1(shift) - shift, abs=2e-3)
    assert moved == steps and metrics["kl_stop"] == float(not steps)


@pytest.mark.parametrize("token_mean", [False, True])
def test_a_step_backpropagated_a_turn_at_a_time_follows_the_gradient_of_the_whole_mini_batchs_loss(
        folder, policy, token_mean):
    """update_actor and update_critic sum per-turn backward passes so that a whole rollout fits in memory;
    the step must still be the gradient of the mini-batch's loss written in one piece."""
    from agent_node.tiny_model import sample_dialogue
    from trainer.rl.critic import Critic
    from trainer.run.processes import Processes
    from trainer.rl.config import PPOConfig
    from trainer.rl.ppo import Experience, update_actor, update_critic

    cfg = PPOConfig(token_mean=token_mean, temperature=1.0, max_grad_norm=1e9)
    batch = []
    for i, adv in enumerate((1.5, -0.5, 0.8)):
        system, user, _ = sample_dialogue(random.Random(20 + i), "low")
        prompt = Prompt(system, user, np.random.default_rng(i).integers(0, 256, (56, 56, 3), dtype=np.uint8))
        g = policy.generate(prompt, SamplingOptions(max_new_tokens=3 + 3 * i, temperature=1.0, seed=i))
        n = len(g.token_ids)
        batch.append(Experience(prompt, g.token_ids, torch.tensor(g.logprobs) - 0.1 * i, torch.full((n,), adv),
                                torch.tensor([0.2 * i]), torch.tensor([adv + 0.2 * i])))
    procs = Processes(0, 1, "cpu", False)

    def check(model, whole_loss, step):
        """SGD with lr 1 moves each weight by minus its gradient; compare with the one-piece loss's."""
        params = [p for p in model.parameters() if p.requires_grad]
        before = [p.detach().clone() for p in params]
        model.train()
        model.zero_grad()
        whole_loss().backward()
        expected = [p.grad.clone() for p in params]
        step(torch.optim.SGD(params, lr=1.0))
        model.eval()
        with torch.no_grad():
            for p, b, g in zip(params, before, expected):
                assert torch.allclose(b - p, g, atol=1e-6, rtol=1e-4)
                p.copy_(b)                   # the module-wide policy stays as the other tests expect it

    def actor_loss():
        scored = [policy.score_response(e.prompt, e.token_ids, cfg.temperature, cfg.top_p) for e in batch]
        loss, _ = policy_loss([s[0] for s in scored], [e.old_logprobs for e in batch],
                              [e.advantages for e in batch], cfg.clip, token_mean)
        return loss - cfg.entropy_coef * entropy([s[1] for s in scored], token_mean)

    def critic_loss():
        values = torch.cat([critic.value(e.prompt)[None] for e in batch])
        old = torch.cat([e.old_values for e in batch])
        return value_loss(values, old, torch.cat([e.returns for e in batch]) - old, cfg.value_clip)

    critic = Critic(folder)
    check(policy.model, actor_loss, lambda opt: update_actor(policy, None, opt, batch, cfg, procs))
    check(critic, critic_loss, lambda opt: update_critic(critic, opt, batch, cfg, procs))


def test_whitened_advantages_have_mean_0_and_std_1_over_tokens_and_leave_the_value_targets():
    from trainer.run.processes import Processes
    from trainer.rl.ppo import Experience, whiten_advantages

    turns = [(3, -2.0), (1, -1.0), (4, -0.5)]   # (tokens, A_t): all negative, as under an optimistic critic
    batch = [Experience(None, [0] * n, torch.zeros(n), torch.full((n,), a), torch.tensor([1.0]),
                        torch.tensor([a + 1.0])) for n, a in turns]
    out = whiten_advantages(batch, Processes(0, 1, "cpu", False))
    flat = torch.cat([e.advantages for e in out])
    assert flat.mean().item() == pytest.approx(0.0, abs=1e-6)
    assert flat.std(correction=0).item() == pytest.approx(1.0, abs=1e-5)
    assert out[2].advantages[0] > 0 > out[0].advantages[0]       # the order of the turns is kept
    assert [e.returns.item() for e in out] == [a + 1.0 for _, a in turns]


@pytest.fixture(scope="module")
def episode(policy):
    """A three-turn episode the tiny policy played, with rewards 0, 1 and 5."""
    from agent_node.tiny_model import sample_dialogue
    from trainer.rl.rollout import EpisodeRecord, TurnRecord

    turns = []
    for k, reward in enumerate((0.0, 1.0, 5.0)):
        system, user, _ = sample_dialogue(random.Random(k), "low")
        prompt = Prompt(system, user, np.random.default_rng(k).integers(0, 256, (56, 56, 3), dtype=np.uint8))
        g = policy.generate(prompt, SamplingOptions(max_new_tokens=6, temperature=1.0, seed=k))
        turns.append(TurnRecord(prompt, g.token_ids, g.logprobs, g.text, True, reward=reward))
    return EpisodeRecord("/ppo0", "e0", "base", 0, "train", 0, success=True, turns=turns)


def run_update(folder, episode, iteration, **cfg):
    """trainer.rl.ppo.update on a fresh actor and critic from ``folder`` over one episode or a list of them:
    (losses, actor moved, critic moved)."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from trainer.rl.critic import Critic

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    episodes = episode if isinstance(episode, list) else [episode]
    return update_and_watch(iteration, episodes, actor, critic, PPOConfig(minibatch_turns=2, temperature=1.0, **cfg))


def update_and_watch(iteration, episodes, actor, critic, cfg, lr: float = 1e-3):
    """trainer.rl.ppo.update with fresh AdamW optimizers: (losses, actor moved, critic moved)."""
    from trainer.rl.ppo import update
    from trainer.run.processes import Processes

    actor_params = [p for p in actor.model.parameters() if p.requires_grad]
    critic_params = [p for p in critic.parameters() if p.requires_grad]
    before = [p.detach().clone() for p in actor_params + critic_params]
    losses = update(iteration, episodes, actor, critic, None, torch.optim.AdamW(actor_params, lr=lr),
                    torch.optim.AdamW(critic_params, lr=lr), cfg, random.Random(0), Processes(0, 1, "cpu", False))
    moved = [not torch.equal(a, b) for a, b in zip(before, actor_params + critic_params)]
    return losses, any(moved[:len(actor_params)]), any(moved[len(actor_params):])


@pytest.mark.parametrize("iteration, warmup, actor_moves", [(0, 2, False), (1, 2, True), (0, 0, True)])
def test_the_warm_up_rollout_trains_only_the_critic(folder, episode, iteration, warmup, actor_moves):
    """In the first iteration the critic fits the rollout and the actor keeps the EPL weights; from the
    next rollout on both move. Without a warm-up the actor moves from the first rollout."""
    losses, actor_moved, critic_moved = run_update(folder, episode, iteration, critic_warmup=warmup)
    assert critic_moved, "the critic did not train"
    assert actor_moved == actor_moves
    steps = losses[1:]
    assert len(steps) == (2 * warmup if iteration == 0 and warmup else 2)     # 3 turns: mini-batches of 2 and 1
    assert all(("policy_loss" in m) == actor_moves for m in steps)
    assert losses[0]["explained_variance"] == pytest.approx(0.0, abs=1e-6)   # the head starts at zero


@pytest.mark.parametrize("ridge", [0.0, 1e-6])
def test_the_critic_fit_sets_the_head_to_the_first_rollouts_value_targets(folder, episode, ridge):
    """With ``critic_fit`` the warm-up starts from a least-squares head on the first rollout's turns (three
    turns, so it interpolates their λ-returns under the zero head); without it, and with optimizers that
    cannot move anything, the values stay zero."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from trainer.rl.advantages import turn_level_gae
    from trainer.rl.critic import Critic
    from trainer.run.processes import Processes
    from trainer.rl.config import PPOConfig
    from trainer.rl.ppo import update

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    frozen = lambda module: torch.optim.AdamW([p for p in module.parameters() if p.requires_grad], lr=0.0)  # noqa: E731
    # float32: the fit interpolates three turns, so it is as exact as the states it is given
    cfg = PPOConfig(minibatch_turns=2, temperature=1.0, critic_warmup=1, critic_fit=ridge, bf16="off")
    update(0, [episode], actor, critic, None, frozen(actor.model), frozen(critic), cfg, random.Random(0),
           Processes(0, 1, "cpu", False))
    with torch.no_grad():
        values = [critic.value(t.prompt).item() for t in episode.turns]
    targets = turn_level_gae([t.reward for t in episode.turns], [0.0] * 3, cfg.gamma, cfg.lam, 0.0)
    assert values == (pytest.approx(targets, abs=1e-3) if ridge else [0.0] * 3)


def test_every_epoch_reuses_the_advantages_scored_before_the_first_step(folder, episode, monkeypatch):
    import trainer.rl.ppo

    scored = []
    real = trainer.rl.ppo.experiences
    monkeypatch.setattr(trainer.rl.ppo, "experiences", lambda *a: scored.append(1) or real(*a))
    losses, actor_moved, _ = run_update(folder, episode, 1, update_epochs=3)
    assert actor_moved and len(losses) == 1 + 3 * 2 and len(scored) == 1


def test_drop_settled_updates_only_on_a_layout_whose_episodes_ended_differently(folder, episode):
    """Two plays of a layout with the same task return teach nothing and move neither model; one that
    reached a subgoal the other missed makes all six turns the batch (behaviour terms do not count)."""
    behaved = dataclasses.replace(episode, turns=[dataclasses.replace(t, reward_terms=(0.0, 0.0, -0.5))
                                                  for t in episode.turns])
    losses, actor_moved, critic_moved = run_update(folder, [episode, behaved], 1, drop_settled=True)
    assert losses[0]["update_turns"] == 0 and len(losses) == 1 and not actor_moved and not critic_moved
    reached = dataclasses.replace(behaved, turns=[dataclasses.replace(behaved.turns[0], reward_terms=(0.0, 1.0, 0.0)),
                                                  *behaved.turns[1:]])
    losses, actor_moved, critic_moved = run_update(folder, [episode, reached], 1, drop_settled=True)
    assert losses[0]["update_turns"] == 6 and actor_moved and critic_moved


def test_explained_variance_by_hand():
    from trainer.run.processes import Processes
    from trainer.rl.ppo import Experience, explained_variance

    def batch(values, returns):
        return [Experience(None, [0], torch.zeros(1), torch.tensor([r - v]), torch.tensor([v]), torch.tensor([r]))
                for v, r in zip(values, returns)]

    procs = Processes(0, 1, "cpu", False)
    returns = [1.0, 2.0, 3.0, 6.0]                        # variance 3.5
    assert explained_variance(batch(returns, returns), procs) == pytest.approx(1.0)
    assert explained_variance(batch([0.0] * 4, returns), procs) == pytest.approx(0.0)   # a constant explains none
    # residuals 0.5, -0.5, 0.5, -0.5: variance 0.25, so 1 - 0.25 / 3.5
    assert explained_variance(batch([0.5, 2.5, 2.5, 6.5], returns), procs) == pytest.approx(1 - 0.25 / 3.5)


@pytest.mark.parametrize("gae, bootstrap", [("turn", True), ("token", True), ("bi", False), ("bi", True)])
def test_each_estimator_scores_the_rollout_as_its_reference_and_one_update_moves_both_models(folder, episode, gae,
                                                                                             bootstrap):
    """`experiences()` wires the critic's values into the estimator (checked against the references of
    test_advantages.py) for a truncated episode, bootstrapped from V(x_{T+1}) or not; `update()` then
    steps actor and critic on them."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from tests.trainer.rl.test_advantages import reference_bi, reference_token, reference_turn
    from trainer.rl.critic import Critic
    from trainer.rl.ppo import experiences

    torch.manual_seed(0)
    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    torch.nn.init.normal_(critic.head.weight, std=0.5)   # values that differ from turn to turn and token to token
    cut = dataclasses.replace(episode, success=False, truncated=True, final_prompt=episode.turns[0].prompt)
    cfg = PPOConfig(gae=gae, bootstrap_truncated=bootstrap, gamma=0.9, lam=0.8, token_gamma=0.95, token_lam=0.9,
                    minibatch_turns=2, temperature=1.0)
    batch = experiences([cut], critic, cfg)
    rewards = [t.reward for t in cut.turns]
    with torch.no_grad():
        last = critic.value(cut.final_prompt).item() if bootstrap else 0.0
        states = [critic.value(t.prompt).item() for t in cut.turns]
        tokens = [critic.token_values(t.prompt, t.token_ids).tolist() for t in cut.turns]
    if gae == "turn":
        expected = [[a] * len(t.token_ids) for a, t in zip(reference_turn(rewards, states, 0.9, 0.8, last), cut.turns)]
        values = [[v] for v in states]
    else:
        reference = reference_token if gae == "token" else reference_bi
        expected, values = reference(rewards, tokens, 0.9, 0.8, 0.95, 0.9, last), tokens
    assert last != 0.0 or not bootstrap
    for e, want, v in zip(batch, expected, values):
        assert e.advantages.tolist() == pytest.approx(want, abs=1e-5)
        assert e.old_values.tolist() == pytest.approx(v, abs=1e-6)
        assert e.returns.tolist() == pytest.approx([a + b for a, b in zip(want[:len(v)], v)], abs=1e-5)
    losses, actor_moved, critic_moved = update_and_watch(1, [cut], actor, critic, cfg)
    assert actor_moved and critic_moved
    assert all(math.isfinite(m[k]) for m in losses[1:] for k in ("policy_loss", "value_loss", "approx_kl"))


def test_a_bf16_backbone_rolls_out_rescores_and_takes_one_update(folder):
    """The tiny model loaded in bfloat16 (as a bf16 checkpoint loads on a GPU) plays two turns, re-scores
    them, and takes one PPO update with a bf16 critic (the value head reads float32). Re-scoring a bf16
    rollout does not reproduce its log-probs exactly: the drift is measured and must stay far inside the
    ratio clip (0.2)."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.tiny_model import sample_dialogue
    from trainer.rl.critic import Critic
    from trainer.rl.ppo import experiences
    from trainer.rl.rollout import EpisodeRecord, TurnRecord

    actor = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu", dtype="bfloat16"))
    critic = Critic(folder, dtype="bfloat16")
    assert actor.model.dtype == critic.backbone.model.dtype == torch.bfloat16
    assert critic.head.weight.dtype == torch.float32
    turns, drift = [], []
    for k, reward in enumerate((0.0, 1.0)):
        system, user, _ = sample_dialogue(random.Random(k), "low")
        prompt = Prompt(system, user, np.random.default_rng(k).integers(0, 256, (56, 56, 3), dtype=np.uint8))
        g = actor.generate(prompt, SamplingOptions(max_new_tokens=12, temperature=1.0, seed=k))
        with torch.no_grad():
            drift.append((actor.response_logprobs(prompt, g.token_ids) - torch.tensor(g.logprobs)).abs())
        turns.append(TurnRecord(prompt, g.token_ids, g.logprobs, g.text, True, reward=reward))
    drift = torch.cat(drift)
    assert drift.max() < 0.05, drift
    ep = EpisodeRecord("/ppo0", "bf16", "base", 0, "train", 0, success=True, turns=turns)
    cfg = PPOConfig(gae="bi", minibatch_turns=2, temperature=1.0)
    batch = experiences([ep], critic, cfg)
    assert all(e.advantages.dtype == e.old_values.dtype == e.returns.dtype == torch.float32 for e in batch)
    losses, actor_moved, critic_moved = update_and_watch(1, [ep], actor, critic, cfg, lr=1e-2)
    assert actor_moved and critic_moved
    assert all(math.isfinite(m["value_loss"]) and math.isfinite(m["policy_loss"]) for m in losses[1:])
    print(f"[bf16] {drift.numel()} tokens re-scored: |log p - log p_rollout| mean {drift.mean():.1e}, "
          f"max {drift.max():.1e}")
