"""Environment-anchored priors: supervision from the same environment that is not the trajectory itself.

The paper builds them from the whole training set, a pool several times larger than the recorded
trajectories, and that is their point: they teach the environment, not the demonstrated layouts. So they
read their own sources besides the demonstration bags: task plans of many training episodes
(`era sim plans`, JSONL) at the high level, and bags of freshly reset scenes (`era collect --resets-only`)
at the low level.

High level (EB-ALFRED): masked action modeling and action sequence reordering over solved action
sequences, each with a reasoning trace. The paper had GPT-4o write the traces; here they are derived by
rules from the sequence (what each skill needs and does, given what the robot holds and has found so
far), so the trace never contradicts the action space. Optionally (off by default, not one of the
paper's datasets) action-id lookups: the agent's system prompt with an episode's numbered skill set, and
the ids of some of its skills. A randomly initialised model does not learn from the trajectories alone to
copy an id out of that list (docs/results.md, "The id lookup"); a pretrained VLM does not need them.

Low level (EB-Manipulation): absolute, relative and combined coordinate grounding questions on camera
frames, answered from the simulator's ground truth (grid coordinates, left-to-right order, the rule-based
colour/shape label of the visual description), subsampled to the paper's 4,444 : 2,000 : 8,888. Question
and answer strings are the paper's.
"""
from __future__ import annotations

import json
import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from era_ros.bags.reader import Episode
from era_ros.errors import InputError
from era_ros.agent_framework.prompts import system_prompt
from era_ros.contract.action_space import Skill, parse_skill_name
from era_ros.contract.messages import HIGH, LOW, KIND_SKILL, ObjectState
from era_ros.agent_framework.visual_description import label, left_to_right
from trainer.epl.sample import ENV_ANCHORED, Sample

MASKED_ACTION = "masked_action_modeling"
REORDERING = "action_sequence_reordering"
ACTION_IDS = "action_id_lookup"
ABSOLUTE = "absolute_grounding"
RELATIVE = "relative_grounding"
COMBINED = "combined_grounding"
SUBTYPES = {HIGH: (MASKED_ACTION, REORDERING, ACTION_IDS), LOW: (ABSOLUTE, RELATIVE, COMBINED)}

MASK = "[MASK]"
_ORDINALS = ("", "second ", "third ", "fourth ", "fifth ", "sixth ", "seventh ", "eighth ", "ninth ", "tenth ")


@dataclass
class EnvAnchoredConfig:
    seed: int = field(default=0, metadata={"help": "seed of the masked positions, shuffles and 'No' relations"})
    masks_per_sequence: int = field(default=0, metadata={
        "help": "masked-action samples per action sequence, at distinct random positions; 0: one per position"})
    reorderings_per_sequence: int = field(default=1, metadata={"help": "shuffled copies of each action sequence"})
    id_lookups_per_plan: int = field(default=0, metadata={
        "help": "action-id lookup samples per plan whose skill set is known (a demonstration's, or a plan file "
                "row's 'skills'); not one of the paper's datasets, 0: none"})
    ids_per_lookup: int = field(default=6, metadata={"help": "skills asked about in one action-id lookup sample"})
    distinct_scenes_only: bool = field(default=True, metadata={
        "help": "grounding: skip a frame whose objects and coordinates equal the previous frame's of the episode"})
    grounding_ratio: tuple[int, ...] = field(default=(4444, 2000, 8888), metadata={
        "help": "absolute : relative : combined grounding samples (the paper's counts); the questions are "
                "subsampled to it, keeping as many as the scarcest type allows (empty: keep every question)"})


@dataclass(frozen=True)
class Plan:
    """A solved task: its instruction and the skill names that solved it, from a demonstration or a plan file."""

    episode_id: str
    instruction: str
    actions: tuple[str, ...]
    skills: tuple[Skill, ...] = ()   # the episode's numbered skill set, where known


class PlanFileError(InputError):
    """A plan file that cannot be read; the message names the file and line."""


def load_plans(paths: Sequence[str | Path]) -> list[Plan]:
    """The plans of `era sim plans` JSONL files. A malformed line stops the build, naming file and line:
    a plan with a wrong action would teach a wrong plan."""
    plans = []
    for path in paths:
        try:
            lines = Path(path).read_text().splitlines()
        except OSError as exc:
            raise PlanFileError(f"{path}: cannot read the plan file ({exc.strerror})") from exc
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                actions = row["actions"]
                if not (isinstance(row["instruction"], str) and isinstance(actions, list) and actions
                        and all(isinstance(a, str) and a for a in actions)):
                    raise ValueError("needs an instruction string and a non-empty list of skill names")
                skills = row.get("skills", [])
                if not (isinstance(skills, list) and all(
                        isinstance(s, list) and len(s) == 2 and isinstance(s[0], int) and isinstance(s[1], str)
                        for s in skills)):
                    raise ValueError("'skills' must be a list of [id, name] pairs")
                plans.append(Plan(str(row["episode_id"]), row["instruction"], tuple(actions),
                                  tuple(Skill(i, name) for i, name in skills)))
            except (ValueError, KeyError, TypeError) as exc:
                why = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
                raise PlanFileError(f"{path}:{number}: not a plan ({why})") from exc
    return plans


# ---------------------------------------------------------------------------------------------- high level
def _quote_list(actions: list[str]) -> str:
    return json.dumps(actions, ensure_ascii=False)


def expert_sequence(episode: Episode) -> list[str]:
    """The skill names the expert executed successfully, in order (a refused skill is not part of a plan)."""
    out = []
    for turn in episode.turns():
        nxt = episode.observations.get(turn.observation.step + 1)
        if turn.action is not None and turn.action.kind == KIND_SKILL and nxt is not None and nxt.last_action_valid:
            out.append(turn.action.skill_name)
    return out


def purposes(actions: list[str]) -> list[str]:
    """Why each skill is there, following what the robot holds and where it stands along the sequence."""
    held, at, out = "", "", []
    for action in actions:
        verb, obj = parse_skill_name(action) or (action, "")
        if verb == "find":
            why = f"navigate to the {obj}, since an object must be located before the robot can interact with it"
            at = obj
        elif verb == "pick up":
            why = f"pick up the {obj}, which is possible now that the robot is next to it with a free hand"
            held = obj
        elif verb == "put down":
            why = (f"put the {held or 'object in hand'} down into the {at}" if at else "put down the object in hand")
            held = ""
        elif verb == "drop":
            why, held = f"drop the {held or 'object in hand'}", ""
        elif verb == "open":
            why = f"open the {obj} so that things can be put into it or taken out of it"
        elif verb == "close":
            why = f"close the {obj} again"
        elif verb == "turn on":
            why = f"turn on the {obj} to use it"
        elif verb == "turn off":
            why = f"turn off the {obj} once it has done its work"
        elif verb == "slice":
            why = f"slice the {obj}"
        else:
            why = f"{action}"
        out.append(why)
    return out


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def masked_action_sample(instruction: str, actions: list[str], t: int) -> tuple[str, str]:
    """The paper's masked action modeling prompt, and a step-by-step trace ending in the answer."""
    masked = actions[:t] + [MASK] + actions[t + 1:]
    prompt = (f'You are a household assistant. You are given an instruction: "{instruction}" and an incomplete '
              f"action sequence: {_quote_list(masked)}. Please identify the missing action to complete the sequence.")
    why = purposes(actions)
    lines = []
    for i, action in enumerate(masked, start=1):
        if action == MASK:
            lines.append(f"{i}. **{MASK}**: This is the missing action that needs to be identified.")
        else:
            lines.append(f"{i}. **{_cap(action)}**: The robot needs to {why[i - 1]}.")
    where = (f'after "{actions[t - 1]}"' if t > 0 else "first") + (
        f' and before "{actions[t + 1]}"' if t + 1 < len(actions) else ", last")
    answer = actions[t]
    response = (f'To complete the logical chain for the instruction "{instruction}", we need to ensure that the '
                "sequence of actions aligns with the goal. Let's break down the sequence step by step:\n\n"
                + "\n".join(lines) + "\n\n"
                f"Given the context, the step {where} must {why[t]}. "
                f'Therefore, the missing action is "{answer}". To complete the logical chain for the instruction '
                f'"{instruction}", the missing action is "{answer}". The complete and correct sequence is: '
                f"{_quote_list(actions)}.")
    return prompt, response


def reordering_sample(instruction: str, actions: list[str], shuffled: list[str]) -> tuple[str, str]:
    prompt = (f'You are a household assistant. You are given the instruction: "{instruction}" The randomized '
              f"action sequences are {_quote_list(shuffled)}. Your task is to generate the correct sequence of "
              "actions to accomplish the instruction.")
    why = purposes(actions)
    steps = []
    for i, w in enumerate(why):
        lead = "First" if i == 0 else "Finally" if i == len(why) - 1 else ("Then" if i % 2 else "Next")
        steps.append(f"{lead}, I need to {w}.")
    response = (f'To accomplish the instruction "{instruction}", I need to follow a logical sequence of actions. '
                + " ".join(steps) + " This order respects what each action requires of the ones before it.\n\n"
                f'As a household assistant, to accomplish the instruction "{instruction}", the correct sequence '
                f"of actions is: {_quote_list(actions)}.")
    return prompt, response


def action_id_sample(skills: Sequence[Skill], asked: Sequence[Skill],
                     skill_list: str = "paper") -> tuple[str, str, str]:
    """(system, user, response): the agent's own system prompt, so the list is the one it reads at every
    turn, and each answer names the skill before its id, as the agent's thought names its next skill (with
    the named list, quoting the entry: "Next I will find a Apple (id 4): [4, 'find a Apple']")."""
    user = ("Give the action id of each of these actions in the available action list: "
            + ", ".join(f"'{s.name}'" for s in asked) + ".")
    quote = (lambda s: f" (id {s.id})") if skill_list == "named" else (lambda s: "")
    response = " ".join(f"Next I will {s.name}{quote(s)}: [{s.id}, '{s.name}']." for s in asked)
    return system_prompt(HIGH, list(skills), skill_list), user, response


def _high_level(plan: Plan, config: EnvAnchoredConfig, rng: random.Random) -> list[Sample]:
    actions, instruction = list(plan.actions), plan.instruction
    out = []

    def sample(subtype: str, pair: tuple[str, str]) -> Sample:
        return Sample(prior=ENV_ANCHORED, system="", user=pair[0], image=None, response=pair[1],
                      subtype=subtype, level=HIGH, episode_id=plan.episode_id)

    positions = list(range(len(actions)))
    if config.masks_per_sequence:
        positions = sorted(rng.sample(positions, min(config.masks_per_sequence, len(positions))))
    out += [sample(MASKED_ACTION, masked_action_sample(instruction, actions, t)) for t in positions]
    if len(set(actions)) > 1:
        for _ in range(config.reorderings_per_sequence):
            shuffled = list(actions)
            while shuffled == actions:
                rng.shuffle(shuffled)
            out.append(sample(REORDERING, reordering_sample(instruction, actions, shuffled)))
    return out


def _lookups(plan: Plan, config: EnvAnchoredConfig, rng: random.Random, skill_list: str) -> list[Sample]:
    out = []
    for _ in range(config.id_lookups_per_plan if plan.skills else 0):
        asked = rng.sample(plan.skills, min(config.ids_per_lookup, len(plan.skills)))
        system, user, response = action_id_sample(plan.skills, asked, skill_list)
        out.append(Sample(prior=ENV_ANCHORED, system=system, user=user, image=None, response=response,
                          subtype=ACTION_IDS, level=HIGH, episode_id=plan.episode_id))
    return out


# ----------------------------------------------------------------------------------------------- low level
def grid_text(o: ObjectState) -> str:
    """An object's grid position as the grounding questions and answers write it."""
    return "[" + ", ".join(str(int(v)) for v in o.grid) + "]"


def relation(index: int, count: int) -> str:
    """'leftmost', 'second leftmost', ... counted from the nearer side (left on a tie)."""
    right = count - 1 - index
    return f"{_ORDINALS[index]}leftmost" if index <= right else f"{_ORDINALS[right]}rightmost"


def grounding_questions(objects: list[ObjectState], rng: random.Random) -> list[tuple[str, str, str]]:
    """(subtype, question, answer) for one frame; objects whose label or coordinates are shared are not
    asked about in the form that would be ambiguous."""
    objs = [o for o in left_to_right(objects) if min(o.grid) >= 0][: len(_ORDINALS)]
    labels = [label(o) for o in objs]
    grids = [grid_text(o) for o in objs]
    rels = [relation(i, len(objs)) for i in range(len(objs))]
    out = []
    for i, o in enumerate(objs):
        if labels.count(labels[i]) == 1:
            out.append((ABSOLUTE, f"What is the 3D coordinate of the {labels[i]}?", grids[i]))
        if grids.count(grids[i]) == 1:
            out.append((ABSOLUTE, f"What object is located at {grids[i]}?", f"The {labels[i]}"))
        out.append((RELATIVE, f"What is the 3D location of the {rels[i]} object?", grids[i]))
        if grids.count(grids[i]) == 1 and len(objs) > 1:
            out.append((COMBINED, f"Is the object located at {grids[i]} the {rels[i]} in the scene?", "Yes"))
            wrong = rng.choice([r for r in rels if r != rels[i]])
            out.append((COMBINED, f"Is the object located at {grids[i]} the {wrong} in the scene?", "No"))
    return out


def _low_level(episode: Episode, config: EnvAnchoredConfig, rng: random.Random) -> list[Sample]:
    out, last = [], None
    for step in sorted(episode.observations):
        obs, state = episode.observations[step], episode.states.get(step)
        if state is None or not state.objects_left_to_right:
            continue
        scene = [(label(o), tuple(o.grid)) for o in left_to_right(state.objects_left_to_right)]
        if config.distinct_scenes_only and scene == last:
            continue
        last = scene
        out += [Sample(prior=ENV_ANCHORED, system="", user=q, image=obs.image, response=a, subtype=kind,
                       level=LOW, episode_id=episode.episode_id, step=step)
                for kind, q, a in grounding_questions(state.objects_left_to_right, rng)]
    return out


def to_ratio(samples: list[Sample], ratio: Sequence[int], rng: random.Random) -> list[Sample]:
    """The grounding samples subsampled to absolute : relative : combined = ratio, in their order."""
    if not ratio:
        return samples
    groups = {kind: [i for i, s in enumerate(samples) if s.subtype == kind] for kind in SUBTYPES[LOW]}
    scale = min(len(groups[kind]) / r for kind, r in zip(SUBTYPES[LOW], ratio))
    keep = set()
    for kind, r in zip(SUBTYPES[LOW], ratio):
        keep.update(rng.sample(groups[kind], int(scale * r)))
    return [s for i, s in enumerate(samples) if i in keep]


def build_env_anchored(episodes: Iterable[Episode], config: EnvAnchoredConfig | None = None,
                       plans: Sequence[Plan] = (), skill_list: str = "paper") -> list[Sample]:
    """Masked-action and reordering samples from the high-level episodes' solved sequences and from
    ``plans`` (a sequence already seen is not repeated), action-id lookups from every one of them that
    has a skill set, in the agent's skill-list style; grounding samples from every low-level frame."""
    config = config or EnvAnchoredConfig()
    episodes = [ep for ep in episodes if ep.task is not None]
    solved = [Plan(ep.episode_id, ep.task.instruction, tuple(expert_sequence(ep)), tuple(ep.task.skills))
              for ep in episodes if ep.task.level == HIGH]
    samples, seen = [], set()
    for plan in solved + list(plans):
        if not plan.actions:
            continue
        rng = random.Random(f"{config.seed}/{plan.episode_id}")
        if (plan.instruction, plan.actions) not in seen:
            seen.add((plan.instruction, plan.actions))
            samples += _high_level(plan, config, rng)
        samples += _lookups(plan, config, rng, skill_list)   # a repeated sequence still comes with a skill set of its own
    grounding = [s for ep in episodes if ep.task.level == LOW
                 for s in _low_level(ep, config, random.Random(f"{config.seed}/{ep.episode_id}"))]
    return samples + to_ratio(grounding, config.grounding_ratio, random.Random(f"{config.seed}/ratio"))
