"""Raw trajectories: the expert's recorded responses as targets, with the prompts the agent would have
seen at each turn.

The prompts are not stored in a bag, so they are rebuilt by the agent's own turn-prompt builder
(era_ros.agent_framework.turn_prompt), fed with the parse of each response exactly as the agent feeds it.
A model fine-tuned on these samples is therefore trained on the very input layout it meets at deployment.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from era_ros.bags.reader import Episode
from era_ros.agent_framework.context import ContextConfig
from era_ros.agent_framework.response import parse_response
from era_ros.agent_framework.turn_prompt import TurnPrompts
from trainer.epl.priors.renumbered import renumbered_copies
from trainer.epl.sample import RAW, Sample


@dataclass
class TrajectoryConfig:
    successful_only: bool = field(default=True, metadata={
        "help": "keep only episodes that reached the goal (the paper's trajectories are expert successes)"})
    context: ContextConfig = field(default_factory=ContextConfig, metadata={
        "help": "the agent's context manager settings; must match the agent the model is trained for"})
    refused_as_targets: bool = field(default=False, metadata={
        "help": "train on turns whose action the environment refused too; off, such a turn (a perturbed "
                "expert's mistake) stays in the later turns' history, where its repair is learned, but is not "
                "a target itself"})
    renumbered_copies: int = field(default=0, metadata={
        "help": "high level: this many more copies of every trajectory, each with the episode's skill list "
                "shuffled and its ids renumbered everywhere, so the action id can only be copied from the list "
                "(trainer.epl.priors.renumbered; ours, not the paper's; 0: none)"})


def usable(episode: Episode, config: TrajectoryConfig) -> bool:
    """A trajectory needs every turn from reset to the end, or the rebuilt histories would be wrong."""
    if episode.task is None or not episode.complete:
        return False
    if any(t.action is None for t in episode.turns()):
        return False
    return episode.success or not config.successful_only


def trajectory_samples(episode: Episode, responses: list[str], prior: str,
                       config: TrajectoryConfig) -> list[Sample]:
    """One sample per turn, the target being ``responses[i]``; turn i's prompt holds the parse of the
    earlier responses, so augmented thoughts also appear in the history as the model will write them."""
    task = episode.task
    prompts = TurnPrompts(config.context)
    prompts.start(task)
    samples = []
    for turn, response in zip(episode.turns(), responses, strict=True):
        obs = turn.observation
        user = prompts.user_prompt(obs)
        if turn.carried_out or config.refused_as_targets:
            samples.append(Sample(prior=prior, system=prompts.system, user=user, image=obs.image, response=response,
                                  level=task.level, episode_id=episode.episode_id, step=obs.step))
        prompts.record(obs.step, parse_response(response, task.level, task.skills))
    return samples + renumbered_copies(samples, task.skills, config.renumbered_copies, episode.episode_id,
                                       config.context.skill_list)


def build_raw(episodes: Iterable[Episode], config: TrajectoryConfig | None = None) -> list[Sample]:
    config = config or TrajectoryConfig()
    samples = []
    for ep in episodes:
        if usable(ep, config):
            samples += trajectory_samples(ep, [t.action.raw_text for t in ep.turns()], RAW, config)
    return samples
