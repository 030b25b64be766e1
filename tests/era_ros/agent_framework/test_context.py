"""Self-summarization keeps the input flat over an episode; a k-step window grows for k turns, then holds."""
import argparse
import json

import pytest

from era_ros.cli import bench_context
from era_ros.agent_framework.context import ContextConfig, ContextManager, approximate_token_count
from era_ros.agent_framework.prompts import history_entry
from era_ros.agent_framework.response import ThoughtFields, format_thought

TURNS = 30
REFLECTION = "The plate was found, so the plan continues with picking it up."


def thought(step: int) -> str:
    # Same token count every turn (a number is one token whatever its digits), so growth is the manager's.
    return format_thought(ThoughtFields(visual_description=f"Step {step}: a counter with a plate.",
                                        reasoning_and_reflection=REFLECTION,
                                        language_plan="1. Pick up the plate. 2. Find the table."))


def run_episode(config: ContextConfig, count_tokens=approximate_token_count) -> ContextManager:
    manager = ContextManager(config, count_tokens)
    manager.reset("Set plate with a spoon in it on the kitchen table")
    for step in range(TURNS):
        manager.prompt()
        manager.record(step, thought(step), "[31, 'find a Plate']", "Last action executed successfully.")
    return manager


def entry_tokens(step: int = 0, keep_reflection: bool = True) -> int:
    text = thought(step) if keep_reflection else thought(step).replace(f" reasoning_and_reflection: {REFLECTION}", "")
    return approximate_token_count(json.dumps(history_entry(step, text, "[31, 'find a Plate']",
                                                            "Last action executed successfully.")))


def test_self_summarization_is_flat_over_30_turns():
    tokens = run_episode(ContextConfig()).input_tokens
    assert len(tokens) == TURNS
    assert tokens[0] < tokens[1]                 # turn 1 has an empty history
    assert set(tokens[1:]) == {tokens[1]}        # every later turn carries exactly one entry
    assert tokens[1] - tokens[0] == entry_tokens()


def test_no_history_is_flat_at_the_empty_prompt():
    tokens = run_episode(ContextConfig(history_steps=0)).input_tokens
    assert set(tokens) == {tokens[0]}


@pytest.mark.parametrize("k", [1, 3, 5])
@pytest.mark.parametrize("keep_reflection", [True, False])
def test_k_step_history_grows_by_one_entry_per_turn_until_k(k, keep_reflection):
    tokens = run_episode(ContextConfig(history_steps=k, keep_reflection=keep_reflection)).input_tokens
    one = entry_tokens(keep_reflection=keep_reflection)
    for turn in range(1, TURNS):
        # Turn t shows min(t, k) entries; each entry after the first also adds the list's comma.
        added = 0 if turn > k else one + (turn > 1)
        assert tokens[turn] - tokens[turn - 1] == added, turn


def test_full_history_grows_linearly():
    tokens = run_episode(ContextConfig(history_steps=None)).input_tokens
    steps = {b - a for a, b in zip(tokens[1:], tokens[2:])}
    assert steps == {entry_tokens() + 1}


def test_the_window_keeps_the_latest_turns_in_order():
    history = run_episode(ContextConfig(history_steps=3)).interaction_history()
    assert [e["step_id"] for e in history] == [27, 28, 29]


def test_without_reflection_only_the_reflection_is_dropped():
    entry = run_episode(ContextConfig(keep_reflection=False)).interaction_history()[0]
    assert entry["thinking"] == "visual_description: Step 29: a counter with a plate. " \
                                "language_plan: 1. Pick up the plate. 2. Find the table."
    assert entry["action"] == "[31, 'find a Plate']"
    assert entry["env_feedback"] == "Last action executed successfully."


def test_any_token_counter_can_be_plugged_in():
    manager = ContextManager(ContextConfig(), count_tokens=len)
    manager.reset("Set plate with a spoon in it on the kitchen table")
    text = manager.prompt()
    assert manager.input_tokens == [len(text)] and len(text) != approximate_token_count(text)


def test_reset_starts_a_fresh_episode():
    manager = run_episode(ContextConfig())
    manager.reset("Another task")
    assert manager.interaction_history() == [] and manager.input_tokens == []
    assert manager.prompt().startswith("instruction: Another task\ninteraction_history: []\n")


def test_negative_history_is_refused():
    with pytest.raises(ValueError):
        ContextManager(ContextConfig(history_steps=-1))


def test_bench_prints_the_table_and_json_last(capsys):
    parser = argparse.ArgumentParser()
    bench_context.register(parser.add_subparsers(dest="target", required=True))
    args = parser.parse_args(["context", "--level", "low", "--turns", "8", "--json"])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    data = json.loads(lines[-1])
    ours = data["variants"]["1 step (ERA)"]["tokens_per_turn"]
    full = data["variants"]["full history"]["tokens_per_turn"]
    assert len(ours) == 8 and set(ours[1:]) == {ours[1]}
    assert all(b > a for a, b in zip(full, full[1:]))
    assert lines[0].startswith("Input tokens per turn")
