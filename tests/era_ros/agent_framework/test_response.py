"""The parser over well-formed and broken outputs of both levels, and a property test that it never raises."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import HIGH, KIND_NONE, KIND_SKILL, KIND_VECTOR, LOW
from era_ros.agent_framework.response import (ACTION_END, ACTION_START, THINK_END, THINK_START, ParseError, ParsedResponse,
                              ThoughtFields, format_response, format_skill_action, format_thought,
                              format_vector_action, parse_response, split_thought, to_agent_action)

SKILLS = [Skill(0, "find a Plate"), Skill(1, "pick up the Plate"), Skill(2, "find a Spoon"),
          Skill(3, "put down the object in hand")]
THOUGHT = ("This is the first step in the episode, I should start by formulating the first plan: "
           "visual_description: A kitchen counter with a plate. reasoning_and_reflection: The plate is "
           "visible, pick it up. language_plan: 1. Find the plate. 2. Pick it up.")
CONTINUE = ("Based on the interaction history and current observation, I am in the middle of the last plan "
            "and will continue carrying it out.")
T = f"{THINK_START}{THOUGHT}{THINK_END}"          # a well-formed thought block
A, Z = ACTION_START, ACTION_END
GOOD_SKILL = f"{A}[0, 'find a Plate']{Z}"
GOOD_VECTOR = f"{A}[35, 15, 27, 0, 60, 0, 1]{Z}"
GARBAGE = "".join(chr(33 + (i * 7919) % 90) for i in range(10_000))   # 10 kB of printable noise

E = ParseError
# (level, output, expected error or None for a usable output)
CASES = [
    # --- high level, usable
    (HIGH, T + GOOD_SKILL, None),
    (HIGH, f"{THINK_START}{CONTINUE}{THINK_END}{A}[1, 'pick up the Plate']{Z}", None),
    (HIGH, f'{T}{A}[2, "find a Spoon"]{Z}', None),
    (HIGH, f"  {T}\n{A} [3,'put down the object in hand'] {Z}\n", None),
    (HIGH, f"{T}{A}[0, 'Find a plate']{Z}", None),
    (HIGH, f"{THINK_START}{THINK_END}{GOOD_SKILL}", None),
    # --- high level, unusable
    (HIGH, "", E.EMPTY),
    (HIGH, " \n\t ", E.EMPTY),
    (HIGH, GARBAGE, E.MISSING_THINK),
    (HIGH, GOOD_SKILL, E.MISSING_THINK),
    (HIGH, T, E.MISSING_ACTION),
    (HIGH, f"{THINK_START}I will find the pla", E.TRUNCATED),
    (HIGH, f"{THINK_START}I will find the plate<|think_en", E.TRUNCATED),
    (HIGH, f"{T}{A}[0, 'find a Pl", E.TRUNCATED),
    (HIGH, f"{GOOD_SKILL}{T}", E.MISPLACED_TAGS),
    (HIGH, f"{THINK_END}{T}{GOOD_SKILL}", E.MISPLACED_TAGS),
    (HIGH, f"{T}{GOOD_SKILL}<|im_end|>", E.MISPLACED_TAGS),
    (HIGH, f"Sure! {T}{GOOD_SKILL}", E.STRAY_TEXT),
    (HIGH, f"{T}The action is: {GOOD_SKILL}", E.STRAY_TEXT),
    (HIGH, f"{T}{GOOD_SKILL} Done.", E.STRAY_TEXT),
    (HIGH, f"{THINK_START}plan {A}[1, 'pick up the Plate']{Z}{THINK_END}{GOOD_SKILL}", E.INJECTED_TOKEN),
    (HIGH, f"{THINK_START}plan <|im_start|>assistant{THINK_END}{GOOD_SKILL}", E.INJECTED_TOKEN),
    (HIGH, f"{THINK_START}a {THINK_START} b{THINK_END}{GOOD_SKILL}", E.INJECTED_TOKEN),
    (HIGH, f"{T}{A}[0, 'find a Plate']<|vision_start|>{Z}", E.INJECTED_TOKEN),
    (HIGH, f"{T}{GOOD_SKILL}{A}[1, 'pick up the Plate']{Z}", E.SEVERAL_ACTIONS),
    (HIGH, f"{T}{A}[0, 'find a Plate']{A}[1, 'pick up the Plate']{Z}", E.SEVERAL_ACTIONS),
    (HIGH, f"{T}{A}[0, 'find a Plate'], [1, 'pick up the Plate']{Z}", E.SEVERAL_ACTIONS),
    (HIGH, f"{T}{A}[0, 'find a Plate'] [1, 'pick up the Plate']{Z}", E.SEVERAL_ACTIONS),
    (HIGH, f"{T}{A}[[0, 'find a Plate']]{Z}", E.SEVERAL_ACTIONS),
    (HIGH, f"{T}{A}[4, 'find a Cart']{Z}", E.UNKNOWN_SKILL),
    (HIGH, f"{T}{A}[-1, 'find a Plate']{Z}", E.UNKNOWN_SKILL),
    (HIGH, f"{T}{A}[0, 'pick up the Plate']{Z}", E.SKILL_MISMATCH),
    (HIGH, f"{T}{A}[0.0, 'find a Plate']{Z}", E.NOT_INTEGER),
    (HIGH, f"{T}{A}[0]{Z}", E.WRONG_ARITY),
    (HIGH, f"{T}{A}[0, 'find a Plate', 'now']{Z}", E.WRONG_ARITY),
    (HIGH, f"{T}{A}find a Plate{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}0, 'find a Plate'{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}['find a Plate', 0]{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}[0, find a Plate]{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}[True, 'find a Plate']{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}'[0, 'find a Plate']'{Z}", E.MALFORMED_ACTION),
    (HIGH, f"{T}{A}{Z}", E.MALFORMED_ACTION),
    # --- low level, usable
    (LOW, T + GOOD_VECTOR, None),
    (LOW, f"{THINK_START}{CONTINUE}{THINK_END}\n{A}[35, 15, 17, 0, 60, 0, 0]{Z}", None),
    (LOW, f"{T}{A}[0, 0, 0, 0, 0, 0, 0]{Z}", None),
    (LOW, f"{T}{A}[100, 100, 100, 120, 120, 120, 1]{Z}", None),
    (LOW, f"{T}{A}[35,15,27,0,60,0,1]{Z}", None),
    # --- low level, unusable
    (LOW, GOOD_VECTOR, E.MISSING_THINK),
    (LOW, f"{T}{A}[35, 15, 27", E.TRUNCATED),
    (LOW, f"{T}{A}[35, 15, 27, 0, 60, 0]{Z}", E.WRONG_ARITY),
    (LOW, f"{T}{A}[35, 15, 27, 0, 60, 0, 1, 1]{Z}", E.WRONG_ARITY),
    (LOW, f"{T}{A}[0, 'find a Plate']{Z}", E.WRONG_ARITY),
    (LOW, f"{T}{A}[35.5, 15, 27, 0, 60, 0, 1]{Z}", E.NOT_INTEGER),
    (LOW, f"{T}{A}[35.0, 15, 27, 0, 60, 0, 1]{Z}", E.NOT_INTEGER),
    (LOW, f"{T}{A}[35, 15, 1e2, 0, 60, 0, 1]{Z}", E.NOT_INTEGER),
    (LOW, f"{T}{A}[101, 15, 27, 0, 60, 0, 1]{Z}", E.OUT_OF_RANGE),
    (LOW, f"{T}{A}[35, -1, 27, 0, 60, 0, 1]{Z}", E.OUT_OF_RANGE),
    (LOW, f"{T}{A}[35, 15, 27, 121, 60, 0, 1]{Z}", E.OUT_OF_RANGE),
    (LOW, f"{T}{A}[35, 15, 27, 0, 60, 0, 2]{Z}", E.OUT_OF_RANGE),
    (LOW, f"{T}{A}[{'9' * 400}, 15, 27, 0, 60, 0, 1]{Z}", E.OUT_OF_RANGE),
    (LOW, f"{T}{A}[35, 15, 27, 0, 60, 0, 'open']{Z}", E.MALFORMED_ACTION),
    (LOW, f"{T}{A}[35, 15, 27, 0, 60, 0, nan]{Z}", E.MALFORMED_ACTION),
    (LOW, f"{T}{A}[35 15 27 0 60 0 1]{Z}", E.MALFORMED_ACTION),
    (LOW, f"{T}{A}[{', '.join(['1'] * 300)}]{Z}", E.MALFORMED_ACTION),
    (LOW, f"{T}{A}[[35, 15, 27, 0, 60, 0, 1], [35, 15, 17, 0, 60, 0, 0]]{Z}", E.SEVERAL_ACTIONS),
    (LOW, f"{THINK_START}{GARBAGE}{THINK_END}{GOOD_VECTOR}", None),
    (LOW, f"{THINK_START}{GARBAGE}", E.TRUNCATED),
]


def test_the_table_covers_both_levels_broadly():
    assert len(CASES) >= 40
    assert {level for level, _, _ in CASES} == {HIGH, LOW}
    assert {error for _, _, error in CASES} >= set(ParseError)


@pytest.mark.parametrize("level, text, error", CASES, ids=[f"{i}-{l}-{e or 'ok'}" for i, (l, _, e) in enumerate(CASES)])
def test_parse_table(level, text, error):
    parsed = parse_response(text, level, SKILLS)
    assert parsed.error == error, parsed.message
    assert parsed.ok == (error is None)
    if error is None:
        assert parsed.kind == (KIND_SKILL if level == HIGH else KIND_VECTOR)
        assert parsed.message == ""
    else:
        assert parsed.kind == KIND_NONE and parsed.skill_id is None and parsed.vector is None
        assert parsed.message


def test_usable_outputs_carry_the_action_and_the_thought_fields():
    high = parse_response(T + f"{A}[0, 'Find a plate']{Z}", HIGH, SKILLS)
    assert (high.skill_id, high.skill_name) == (0, "find a Plate")      # the skill set's spelling
    assert high.action_text == "[0, 'Find a plate']"                    # what the model wrote
    assert high.visual_description == "A kitchen counter with a plate."
    assert high.reasoning_and_reflection == "The plate is visible, pick it up."
    assert high.language_plan == "1. Find the plate. 2. Pick it up."
    low = parse_response(T + GOOD_VECTOR, LOW)
    assert low.vector == (35, 15, 27, 0, 60, 0, 1) and all(type(v) is int for v in low.vector)


def test_fields_survive_an_unusable_action():
    parsed = parse_response(T + f"{A}[0, 'pick up the Plate']{Z}", HIGH, SKILLS)
    assert not parsed.ok and parsed.visual_description == "A kitchen counter with a plate."


def test_without_a_skill_set_only_the_syntax_is_checked():
    parsed = parse_response(T + f"{A}[999, 'juggle the Apple']{Z}", HIGH)
    assert parsed.ok and (parsed.skill_id, parsed.skill_name) == (999, "juggle the Apple")


def test_unknown_level_is_a_caller_error():
    with pytest.raises(ValueError):
        parse_response(T + GOOD_SKILL, "mid")


def test_the_papers_example_output_parses():
    output = (f"{THINK_START}This is the first step in the episode, I should start by formulating the first plan: "
              "visual_description: From left to right, I can see a red star at [35, 15, 17], a teal cube at "
              "[57, 18, 18]. reasoning_and_reflection: The task is to pick up the star located at [35, 15, 17]. "
              "language_plan: 1. Move gripper above the red star at [35, 15, 17]\n2. Lower gripper to grasp the "
              f"star{THINK_END}{A}[35, 15, 27, 0, 60, 0, 1]{Z}")
    parsed = parse_response(output, LOW)
    assert parsed.ok
    assert parsed.visual_description == ("From left to right, I can see a red star at [35, 15, 17], a teal cube "
                                         "at [57, 18, 18].")
    assert parsed.reasoning_and_reflection == "The task is to pick up the star located at [35, 15, 17]."
    assert parsed.language_plan == ("1. Move gripper above the red star at [35, 15, 17]\n"
                                    "2. Lower gripper to grasp the star")


def test_format_and_split_thought_are_inverse():
    fields = ThoughtFields(preamble="Start:", visual_description="a red star", reasoning_and_reflection="go",
                           language_plan="1. grasp")
    text = format_thought(fields)
    assert text == "Start: visual_description: a red star reasoning_and_reflection: go language_plan: 1. grasp"
    assert split_thought(text) == fields
    assert split_thought(CONTINUE) == ThoughtFields(preamble=CONTINUE)


def test_formatters_write_the_papers_action_syntax():
    assert format_skill_action(31, "find a Plate") == "[31, 'find a Plate']"
    assert format_vector_action([35, 15, 27.0, 0, 60, 0, 1]) == "[35, 15, 27, 0, 60, 0, 1]"
    with pytest.raises(ValueError):
        format_vector_action([35.5, 15, 27, 0, 60, 0, 1])
    assert format_response("t", "[1, 'x']") == f"{THINK_START}t{THINK_END}{ACTION_START}[1, 'x']{ACTION_END}"


def test_to_agent_action_publishes_usable_and_unusable_outputs():
    raw = T + GOOD_VECTOR
    action = to_agent_action(parse_response(raw, LOW), "ep", 3, raw)
    assert (action.parse_ok, action.kind, action.vector, action.step, action.raw_text) == \
        (True, KIND_VECTOR, (35.0, 15.0, 27.0, 0.0, 60.0, 0.0, 1.0), 3, raw)
    bad = f"{T}{A}[4, 'find a Cart']{Z}"
    action = to_agent_action(parse_response(bad, HIGH, SKILLS), "ep", 4, bad)
    assert not action.parse_ok and action.parse_error.startswith("unknown_skill: ")
    assert action.skill_id == -1 and action.kind == KIND_NONE
    assert action.visual_description == "A kitchen counter with a plate."


# --- property tests: nothing a model can emit makes the parser raise
PIECES = [THINK_START, THINK_END, ACTION_START, ACTION_END, "<|im_end|>", "<|", "|>", "[", "]", "[[", ",", "'",
          '"', "0", "35", "-1", "1.5", "1e999", "9" * 50, " ", "\n", "visual_description:",
          "reasoning_and_reflection:", "language_plan:", "find a Plate", "True", "None", "(", ")", "{", "}", "\\",
          "\x00", "é"]
noisy_text = st.lists(st.one_of(st.sampled_from(PIECES), st.text(max_size=12)), max_size=40).map("".join)


@settings(max_examples=400, deadline=None)
@given(text=st.one_of(st.text(), noisy_text), level=st.sampled_from([HIGH, LOW]), with_skills=st.booleans())
def test_random_text_never_raises(text, level, with_skills):
    parsed = parse_response(text, level, SKILLS if with_skills else None)
    assert isinstance(parsed, ParsedResponse)
    assert parsed.ok == (parsed.error is None)
    assert parsed.ok or parsed.kind == KIND_NONE


thought_text = st.text(st.characters(blacklist_characters="<|"), max_size=200)


@settings(max_examples=200, deadline=None)
@given(thought=thought_text,
       vector=st.tuples(*[st.integers(0, 100)] * 3, *[st.integers(0, 120)] * 3, st.integers(0, 1)))
def test_any_formatted_vector_response_parses_back(thought, vector):
    parsed = parse_response(format_response(thought, format_vector_action(vector)), LOW)
    assert parsed.ok and parsed.vector == vector and parsed.thought == thought.strip()


@settings(max_examples=100, deadline=None)
@given(thought=thought_text, skill=st.sampled_from(SKILLS))
def test_any_formatted_skill_response_parses_back(thought, skill):
    parsed = parse_response(format_response(thought, format_skill_action(skill.id, skill.name)), HIGH, SKILLS)
    assert parsed.ok and (parsed.skill_id, parsed.skill_name) == (skill.id, skill.name)
