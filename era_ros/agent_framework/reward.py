"""ERA's process-level reward r_t = r_success + r_subgoal + r_behavior (paper, "Reward Design").

Values are the seed's Table "reward hyperparameters". Sparse success alone gives long-horizon tasks
almost no learning signal, so subgoals (first-time progress) and behaviour shaping (invalid actions at the
high level, visual-grounding quality at the low level) densify it. The tracker is per episode because
"first time" needs memory; it reads only SimState and AgentAction, so a real-robot driver that cannot fill
a field (no gripper pose, no colours) loses that term, and ``Reward.detail`` says so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from era_ros.agent_framework.visual_description import description_match_ratio
from era_ros.contract.messages import HIGH, LOW, AgentAction, Reward, SimState


@dataclass
class RewardConfig:
    use_success: bool = field(default=True, metadata={"help": "include r_success (reward ablation switch)"})
    use_subgoal: bool = field(default=True, metadata={"help": "include r_subgoal (reward ablation switch)"})
    use_behavior: bool = field(default=True, metadata={"help": "include r_behavior (reward ablation switch)"})
    shaping_steps: int = field(default=0, metadata={
        "help": "give r_subgoal and r_behavior only in the first N training steps, then success only; "
                "0 keeps them for the whole run"})
    high_success: float = field(default=4.0, metadata={"help": "r_success when a high-level task succeeds"})
    low_success: float = field(default=3.0, metadata={"help": "r_success when a low-level task succeeds"})
    subgoal_bonus: float = field(default=1.0, metadata={
        "help": "r_subgoal per newly satisfied subgoal (high), or for a newly approached target object, at "
                "most one per turn (low)"})
    approach_distance: float = field(default=0.2, metadata={
        "help": "metres; a target object counts as approached when the end effector is this close or closer"})
    invalid_action_penalty: float = field(default=-0.5, metadata={
        "help": "high-level r_behavior for an action the env rejects or an output that does not parse"})
    description_bonus: float = field(default=0.5, metadata={"help": "low-level r_behavior when q_t > good_ratio"})
    description_penalty: float = field(default=-0.5, metadata={"help": "low-level r_behavior when q_t < poor_ratio"})
    good_ratio: float = field(default=0.75, metadata={"help": "q_t above this earns description_bonus"})
    poor_ratio: float = field(default=0.25, metadata={"help": "q_t below this earns description_penalty"})


class RewardTracker:
    """The reward of one episode, turn by turn; ``reset`` at every episode start."""

    def __init__(self, config: RewardConfig | None = None):
        self.config = config or RewardConfig()

    def reset(self, initial: SimState, training_step: int = 0) -> None:
        """Subgoals already true at the start are not the agent's doing and earn nothing."""
        if initial.level not in (HIGH, LOW):
            raise ValueError(f"level must be {HIGH!r} or {LOW!r}, got {initial.level!r}")
        self.level = initial.level
        self.shaping = self.config.shaping_steps <= 0 or training_step < self.config.shaping_steps
        self.succeeded = initial.success
        self.satisfied = {i for i, ok in enumerate(initial.subgoals_satisfied) if ok}
        self.approached: set[str] = set()

    def step(self, prev: SimState, cur: SimState, action: AgentAction) -> Reward:
        """``prev`` is the state the agent observed (its description is judged against it), ``cur`` the
        state after the action (success and subgoals are read there)."""
        notes: list[str] = []
        success = self._success(cur, notes) if self.config.use_success else 0.0
        subgoal = behavior = 0.0
        if not self.shaping:
            notes.append(f"shaping off after {self.config.shaping_steps} training steps")
        elif self.level == HIGH:
            if self.config.use_subgoal:
                subgoal = self._high_subgoal(cur, notes)
            if self.config.use_behavior:
                behavior = self._invalid_action(cur, action, notes)
        else:
            if self.config.use_subgoal:
                subgoal = self._approach(cur, notes)
            if self.config.use_behavior:
                behavior = self._grounding(prev, action, notes)
        return Reward(episode_id=cur.episode_id, step=action.step, success=success, subgoal=subgoal,
                      behavior=behavior, total=success + subgoal + behavior, done=cur.done,
                      detail="; ".join(notes))

    def _success(self, cur: SimState, notes: list[str]) -> float:
        if not cur.success or self.succeeded:
            return 0.0
        self.succeeded = True
        value = self.config.high_success if self.level == HIGH else self.config.low_success
        notes.append(f"success {value:+g}")
        return value

    def _high_subgoal(self, cur: SimState, notes: list[str]) -> float:
        if not cur.subgoals_satisfied:
            notes.append("no subgoals from the driver: subgoal term skipped")
            return 0.0
        new = [i for i, ok in enumerate(cur.subgoals_satisfied) if ok and i not in self.satisfied]
        if not new:
            return 0.0
        self.satisfied.update(new)
        names = ", ".join(repr(cur.subgoals[i]) if i < len(cur.subgoals) else f"#{i}" for i in new)
        value = self.config.subgoal_bonus * len(new)
        notes.append(f"subgoal {value:+g} (new: {names})")
        return value

    def _invalid_action(self, cur: SimState, action: AgentAction, notes: list[str]) -> float:
        if action.parse_ok and cur.last_action_valid:
            return 0.0
        why = f"unusable output: {action.parse_error}" if not action.parse_ok else "the env rejected the action"
        notes.append(f"behavior {self.config.invalid_action_penalty:+g} ({why})")
        return self.config.invalid_action_penalty

    def _approach(self, cur: SimState, notes: list[str]) -> float:
        if cur.gripper_position is None:
            notes.append("no gripper pose from the driver: subgoal term skipped")
            return 0.0
        if not cur.target_objects:
            notes.append("no target objects from the driver: subgoal term skipped")
            return 0.0
        positions = {o.name: o.position for o in cur.objects_left_to_right}
        for name in cur.target_objects:   # the paper's pseudocode: the first new target counts, then return
            if name in self.approached:
                continue
            if name not in positions:
                notes.append(f"target {name!r} not among the reported objects")
                continue
            if math.dist(cur.gripper_position, positions[name]) <= self.config.approach_distance:
                self.approached.add(name)
                notes.append(f"subgoal {self.config.subgoal_bonus:+g} (approached: {name})")
                return self.config.subgoal_bonus
        return 0.0

    def _grounding(self, prev: SimState, action: AgentAction, notes: list[str]) -> float:
        objects = prev.objects_left_to_right
        if not objects:
            notes.append("no ground-truth objects: behavior term skipped")
            return 0.0
        if any(not o.type or not o.color for o in objects):
            notes.append("ground truth lacks a type or colour: behavior term skipped")
            return 0.0
        # Judged from the thought even when the action part is unusable, as the paper computes q_t from
        # the visual description alone; no thought at all is an unparsable description, q_t = 0.
        q = description_match_ratio(action.visual_description, objects)
        if q > self.config.good_ratio:
            value = self.config.description_bonus
        elif q < self.config.poor_ratio:
            value = self.config.description_penalty
        else:
            value = 0.0
        notes.append(f"behavior {value:+g} (q_t = {q:.2f})")
        return value
