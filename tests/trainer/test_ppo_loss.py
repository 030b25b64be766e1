"""The PPO objectives against a direct evaluation of the seed's formulas, and a few updates on the real
tiny policy that move probability towards the response with the higher advantage."""
import dataclasses
import math
import os
import random

os.environ["HF_HUB_OFFLINE"] = "1"

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from agent_node.policy import Prompt, SamplingOptions  # noqa: E402
from trainer.advantages import turn_advantages_per_token  # noqa: E402
from trainer.ppo_loss import entropy, kl_to_reference, policy_loss, value_loss  # noqa: E402


def batch(seed=0, lengths=(3, 1, 5)):
    g = torch.Generator().manual_seed(seed)
    old = [-torch.rand(n, generator=g) * 3 for n in lengths]
    new = [o + (torch.rand(n, generator=g) - 0.5) for o, n in zip(old, lengths)]   # ratios e^-0.5 .. e^0.5
    adv = torch.tensor([1.5, -0.7, 0.3])
    return new, old, adv


def test_policy_loss_is_the_papers_formula():
    new, old, adv = batch()
    per_token = turn_advantages_per_token(adv.tolist(), [len(o) for o in old])
    loss, stats = policy_loss(new, old, [torch.tensor(a) for a in per_token], clip=0.2)
    turns, clipped, n = [], 0, 0
    for y_new, y_old, a in zip(new, old, adv.tolist()):
        terms = []
        for lp, lq in zip(y_new.tolist(), y_old.tolist()):
            rho = math.exp(lp - lq)
            terms.append(min(rho * a, min(max(rho, 0.8), 1.2) * a))
            clipped += abs(rho - 1) > 0.2
            n += 1
        turns.append(sum(terms) / len(terms))                 # (1/|y_t|) sum_i
    assert loss.item() == pytest.approx(-sum(turns) / len(turns), abs=1e-6)   # mean over turns
    assert stats.clip_fraction == pytest.approx(clipped / n)


def test_token_mean_weighs_every_token_alike():
    new, old, adv = batch()
    per_token = [torch.full_like(o, float(a)) for o, a in zip(old, adv)]
    loss, _ = policy_loss(new, old, per_token, token_mean=True)
    rho = torch.cat(new).sub(torch.cat(old)).exp()
    a = torch.cat(per_token)
    assert loss.item() == pytest.approx(-torch.min(rho * a, rho.clamp(0.8, 1.2) * a).mean().item(), abs=1e-6)


def test_ratios_start_at_one_and_nothing_is_clipped():
    _, old, adv = batch()
    per_token = turn_advantages_per_token(adv.tolist(), [len(o) for o in old])
    loss, stats = policy_loss([o.clone() for o in old], old, [torch.tensor(a) for a in per_token])
    assert stats.clip_fraction == 0 and stats.approx_kl == pytest.approx(0, abs=1e-7)
    assert loss.item() == pytest.approx(-adv.mean().item(), abs=1e-6)


def test_value_loss_is_the_clipped_regression_to_a_plus_v_old():
    values = torch.tensor([0.0, 2.0, -1.0])
    old = torch.tensor([0.2, 1.0, -1.1])
    adv = torch.tensor([1.0, 0.5, -0.4])
    # targets A + V_old = [1.2, 1.5, -1.5]; V clipped to V_old +- 0.5 = [0.0, 1.5, -1.0]
    unclipped = [(0.0 - 1.2) ** 2, (2.0 - 1.5) ** 2, (-1.0 + 1.5) ** 2]
    clipped = [(0.0 - 1.2) ** 2, (1.5 - 1.5) ** 2, (-1.0 + 1.5) ** 2]
    expected = 0.5 * sum(max(u, c) for u, c in zip(unclipped, clipped)) / 3
    assert value_loss(values, old, adv, clip=0.5).item() == pytest.approx(expected)
    assert value_loss(values, old, adv, clip=0).item() == pytest.approx(0.5 * sum(unclipped) / 3)


def test_entropy_and_kl_by_hand():
    uniform = torch.zeros(2, 4)                        # two tokens, 4-way uniform: entropy log 4 each
    assert entropy([uniform]).item() == pytest.approx(math.log(4))
    same = [torch.tensor([-1.0, -2.0])]
    assert kl_to_reference(same, same).item() == pytest.approx(0.0)
    r = -0.5                                           # log ref - log new
    assert kl_to_reference([torch.tensor([0.0])], [torch.tensor([r])]).item() == pytest.approx(math.exp(r) - 1 - r)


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

    from trainer.ppo import plot_curves

    rows = [{"iteration": i, "episodes": 2, "success": i / 4, "mean_return": i - 2.0, "policy_loss": 0.1 * i,
             "value_loss": 1.0 / (i + 1)} for i in range(4)]
    plot_curves(tmp_path / "curves.png", rows)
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
    from trainer.data_parallel import Processes
    from trainer.ppo import Experience, PPOConfig, update_actor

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
    from trainer.critic import Critic
    from trainer.data_parallel import Processes
    from trainer.ppo import Experience, PPOConfig, update_actor, update_critic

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
    from trainer.data_parallel import Processes
    from trainer.ppo import Experience, whiten_advantages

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
    from trainer.rollout import EpisodeRecord, TurnRecord

    turns = []
    for k, reward in enumerate((0.0, 1.0, 5.0)):
        system, user, _ = sample_dialogue(random.Random(k), "low")
        prompt = Prompt(system, user, np.random.default_rng(k).integers(0, 256, (56, 56, 3), dtype=np.uint8))
        g = policy.generate(prompt, SamplingOptions(max_new_tokens=6, temperature=1.0, seed=k))
        turns.append(TurnRecord(prompt, g.token_ids, g.logprobs, g.text, True, reward=reward))
    return EpisodeRecord("/ppo0", "e0", "base", 0, "train", 0, success=True, turns=turns)


def run_update(folder, episode, iteration, **cfg):
    """trainer.ppo.update on a fresh actor and critic from ``folder`` over one episode or a list of them:
    (losses, actor moved, critic moved)."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from trainer.critic import Critic
    from trainer.data_parallel import Processes
    from trainer.ppo import PPOConfig, update

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    actor_params = [p for p in actor.model.parameters() if p.requires_grad]
    critic_params = [p for p in critic.parameters() if p.requires_grad]
    before = [p.detach().clone() for p in actor_params + critic_params]
    episodes = episode if isinstance(episode, list) else [episode]
    losses = update(iteration, episodes, actor, critic, None, torch.optim.AdamW(actor_params, lr=1e-3),
                    torch.optim.AdamW(critic_params, lr=1e-3), PPOConfig(minibatch_turns=2, temperature=1.0, **cfg),
                    random.Random(0), Processes(0, 1, "cpu", False))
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
    from trainer.advantages import turn_level_gae
    from trainer.critic import Critic
    from trainer.data_parallel import Processes
    from trainer.ppo import PPOConfig, update

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    frozen = lambda module: torch.optim.AdamW([p for p in module.parameters() if p.requires_grad], lr=0.0)  # noqa: E731
    cfg = PPOConfig(minibatch_turns=2, temperature=1.0, critic_warmup=1, critic_fit=ridge)
    update(0, [episode], actor, critic, None, frozen(actor.model), frozen(critic), cfg, random.Random(0),
           Processes(0, 1, "cpu", False))
    with torch.no_grad():
        values = [critic.value(t.prompt).item() for t in episode.turns]
    targets = turn_level_gae([t.reward for t in episode.turns], [0.0] * 3, cfg.gamma, cfg.lam, 0.0)
    assert values == (pytest.approx(targets, abs=1e-3) if ridge else [0.0] * 3)


def test_every_epoch_reuses_the_advantages_scored_before_the_first_step(folder, episode, monkeypatch):
    import trainer.ppo

    scored = []
    real = trainer.ppo.experiences
    monkeypatch.setattr(trainer.ppo, "experiences", lambda *a: scored.append(1) or real(*a))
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
    from trainer.data_parallel import Processes
    from trainer.ppo import Experience, explained_variance

    def batch(values, returns):
        return [Experience(None, [0], torch.zeros(1), torch.tensor([r - v]), torch.tensor([v]), torch.tensor([r]))
                for v, r in zip(values, returns)]

    procs = Processes(0, 1, "cpu", False)
    returns = [1.0, 2.0, 3.0, 6.0]                        # variance 3.5
    assert explained_variance(batch(returns, returns), procs) == pytest.approx(1.0)
    assert explained_variance(batch([0.0] * 4, returns), procs) == pytest.approx(0.0)   # a constant explains none
    # residuals 0.5, -0.5, 0.5, -0.5: variance 0.25, so 1 - 0.25 / 3.5
    assert explained_variance(batch([0.5, 2.5, 2.5, 6.5], returns), procs) == pytest.approx(1 - 0.25 / 3.5)
