"""`era bench context`: input tokens per turn for each context variant of the paper's Table "history length".

A synthetic episode whose turns all have the same size isolates what the context manager adds: flat
with self-summarization, growing until k turns are kept with a k-step window, linear with the full history.
"""
from __future__ import annotations

from era_ros.agent_framework.context import ContextConfig, ContextManager
from era_ros.contract.messages import HIGH, LOW, ObjectState
from era_ros.agent_framework.prompts import additional_info
from era_ros.agent_framework.response import ThoughtFields, format_skill_action, format_thought, format_vector_action
from era_ros.report import add_report_command, at_least, report

VARIANTS = (
    ("0 steps", ContextConfig(history_steps=0)),
    ("1 step (ERA)", ContextConfig(history_steps=1)),
    ("3 steps", ContextConfig(history_steps=3)),
    ("5 steps", ContextConfig(history_steps=5)),
    ("1 w/o refl", ContextConfig(history_steps=1, keep_reflection=False)),
    ("3 w/o refl", ContextConfig(history_steps=3, keep_reflection=False)),
    ("5 w/o refl", ContextConfig(history_steps=5, keep_reflection=False)),
    ("full history", ContextConfig(history_steps=None)),
)

_OBJECTS = [ObjectState(name=f"object_{i}", type=t, color=c, grid=g) for i, (t, c, g) in enumerate([
    ("star", "red", (35, 15, 17)), ("cube", "teal", (57, 18, 18)), ("container", "purple", (49, 37, 17)),
    ("container", "red", (76, 69, 17)), ("cylinder", "yellow", (54, 81, 18))])]


def synthetic_turn(level: str, step: int) -> tuple[str, str, str]:
    """(thought, action, feedback) of one turn; every turn has the same token count."""
    if level == HIGH:
        fields = ThoughtFields(
            visual_description=f"At step {step} the kitchen counter shows a plate, a knife and a toaster.",
            reasoning_and_reflection="The plate was found last turn and the previous plan is still valid, so "
                                     "the next action continues it; no action has failed so far.",
            language_plan="1. Pick up the plate. 2. Find the spoon. 3. Put the spoon on the plate. "
                          "4. Find the dining table. 5. Put the plate down.")
        return format_thought(fields), format_skill_action(31, "find a Plate"), "Last action executed successfully."
    fields = ThoughtFields(
        visual_description="From left to right, I can see a red star at [35, 15, 17], a teal cube at "
                           "[57, 18, 18], a purple container at [49, 37, 17], a red container at [76, 69, 17], "
                           "and a yellow cylinder at [54, 81, 18].",
        reasoning_and_reflection=f"Step {step}: the gripper moved as planned and the star is still at "
                                 "[35, 15, 17], so the plan continues.",
        language_plan="1. Move above the star\n2. Lower and close the gripper\n3. Lift the star\n"
                      "4. Move above the red container\n5. Open the gripper")
    return format_thought(fields), format_vector_action([35, 15, 27, 0, 60, 0, 1]), "Last action was successful."


def measure(level: str, turns: int, config: ContextConfig) -> list[int]:
    manager = ContextManager(config)
    manager.reset("Set plate with a spoon in it on the kitchen table" if level == HIGH
                  else "Pick up the star and place it into the red container.")
    info = additional_info(_OBJECTS) if level == LOW else None
    for step in range(turns):
        manager.prompt(info)
        manager.record(step, *synthetic_turn(level, step))
    return manager.input_tokens


def run(args) -> int:
    tokens = {name: measure(args.level, args.turns, config) for name, config in VARIANTS}
    names = [name for name, _ in VARIANTS]
    rows = [[turn + 1] + [tokens[n][turn] for n in names] for turn in range(args.turns)]
    rows.append(["mean"] + [sum(tokens[n]) / args.turns for n in names])
    data = {"target": "context", "level": args.level, "turns": args.turns,
            "counter": "approximate (words + punctuation)",
            "variants": {name: {"history_steps": config.history_steps, "keep_reflection": config.keep_reflection,
                                "tokens_per_turn": tokens[name], "mean": sum(tokens[name]) / args.turns}
                         for name, config in VARIANTS}}
    report(f"Input tokens per turn ({args.level} level, {args.turns} turns, approximate token count)",
           ["turn"] + names, rows, data, args.json)
    return 0


def register(subparsers) -> None:
    parser = add_report_command(subparsers, "context", run, "input tokens per turn: self-summarization vs k-step "
                                "history", __doc__, "target, level, turns, counter, variants{name: {history_steps, "
                                "keep_reflection, tokens_per_turn, mean}}.")
    parser.add_argument("--level", choices=(HIGH, LOW), default=HIGH, help="which prompt layout to measure")
    parser.add_argument("--turns", type=at_least(1), default=30, help="episode length")
