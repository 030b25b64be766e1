"""The agent's response format: a structured thought and one executable action, between special tokens.

``<|think_start|>thought<|think_end|><|action_start|>action<|action_end|>`` (paper, "Structured Reasoning
and Action"). The thought may carry the three fields ``visual_description:``, ``reasoning_and_reflection:``
and ``language_plan:``; the action is ``[id, 'name']`` at the high level and a 7-integer vector at the low
level. Formatting and parsing live together so the expert's demonstrations and the model's outputs are
read by exactly the same rules. Parsing never raises on model text: an unusable output is a normal event
in RL (it is published, answered with feedback and penalised), so the result says why instead.
"""
from __future__ import annotations

import ast
import re
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from era_ros.contract.action_space import LOW_LEVEL_ARITY, LOW_LEVEL_FIELDS, Skill, low_level_violation, skill_violation
from era_ros.contract.messages import HIGH, KIND_NONE, KIND_SKILL, KIND_VECTOR, LOW, AgentAction

THINK_START, THINK_END = "<|think_start|>", "<|think_end|>"
ACTION_START, ACTION_END = "<|action_start|>", "<|action_end|>"
SPECIAL_TOKENS = (THINK_START, THINK_END, ACTION_START, ACTION_END)

# Any "<|...|>" token: the four ERA tags and the backbone's own (<|im_end|>, <|vision_start|>, ...).
_SPECIAL = re.compile(r"<\|[^<>|\s]{1,64}\|>")
_FIELD = re.compile(r"\b(visual_description|reasoning_and_reflection|language_plan)\s*:", re.IGNORECASE)
# Two bracketed lists side by side ("[..] [..]", "[..], [..]", "[[..], [..]]") are several actions.
_SEVERAL = re.compile(r"\]\s*[,;]?\s*\[")
# Longer than any well-formed action by far; keeps literal_eval away from pathological input.
MAX_ACTION_CHARS = 512


class ParseError(StrEnum):
    """Why an output is unusable; stable codes that tests, logs and feedback can rely on."""

    EMPTY = "empty"
    MISSING_THINK = "missing_think"
    MISSING_ACTION = "missing_action"
    TRUNCATED = "truncated"
    MISPLACED_TAGS = "misplaced_tags"
    INJECTED_TOKEN = "injected_token"
    STRAY_TEXT = "stray_text"
    SEVERAL_ACTIONS = "several_actions"
    MALFORMED_ACTION = "malformed_action"
    WRONG_ARITY = "wrong_arity"
    NOT_INTEGER = "not_integer"
    OUT_OF_RANGE = "out_of_range"
    UNKNOWN_SKILL = "unknown_skill"
    SKILL_MISMATCH = "skill_mismatch"


@dataclass(frozen=True)
class ThoughtFields:
    """A thought cut at its field markers; ``preamble`` is what precedes the first marker."""

    preamble: str = ""
    visual_description: str = ""
    reasoning_and_reflection: str = ""
    language_plan: str = ""


@dataclass(frozen=True)
class ParsedResponse:
    """Everything the agent, the sim feedback and the reward need from one output.

    The thought fields are filled whenever the thought block could be located, even if the action is
    unusable, so logs and datasets keep the model's reasoning.
    """

    ok: bool
    error: ParseError | None = None
    message: str = ""
    kind: str = KIND_NONE
    skill_id: int | None = None
    skill_name: str = ""
    vector: tuple[int, ...] | None = None
    thought: str = ""
    visual_description: str = ""
    reasoning_and_reflection: str = ""
    language_plan: str = ""
    action_text: str = ""


def format_thought(fields: ThoughtFields) -> str:
    """The paper's thought layout: optional preamble, then the non-empty fields, space separated."""
    parts = [fields.preamble.strip()]
    for name in ("visual_description", "reasoning_and_reflection", "language_plan"):
        value = getattr(fields, name).strip()
        if value:
            parts.append(f"{name}: {value}")
    return " ".join(p for p in parts if p)


def split_thought(thought: str) -> ThoughtFields:
    """Cut a thought at its field markers; the first occurrence of a field wins, a missing one is ""."""
    marks = list(_FIELD.finditer(thought))
    if not marks:
        return ThoughtFields(preamble=thought.strip())
    values: dict[str, str] = {}
    for mark, following in zip(marks, marks[1:] + [None]):
        end = following.start() if following else len(thought)
        values.setdefault(mark.group(1).lower(), thought[mark.end():end].strip())
    return ThoughtFields(preamble=thought[:marks[0].start()].strip(), **values)


def format_skill_action(skill_id: int, name: str) -> str:
    return f"[{int(skill_id)}, '{name}']"


def format_vector_action(vector: Sequence[float]) -> str:
    """Integers only: the prompt promises a discrete action, so a fractional value is a caller bug."""
    values = [float(v) for v in vector]
    if not all(v.is_integer() for v in values):
        raise ValueError(f"low-level actions are integers, got {list(vector)}")
    return "[" + ", ".join(str(int(v)) for v in values) + "]"


def format_action(action: AgentAction) -> str:
    """An action as the model writes it, rebuilt from its fields (not from its raw text, which may hold an
    action the driver refused to parse); '' for an action without a kind."""
    if action.kind == KIND_SKILL:
        return format_skill_action(action.skill_id, action.skill_name)
    if action.kind == KIND_VECTOR:
        return format_vector_action(action.vector)
    return ""


def format_response(thought: str, action_text: str) -> str:
    return f"{THINK_START}{thought}{THINK_END}{ACTION_START}{action_text}{ACTION_END}"


class _Unusable(Exception):
    """Raised inside the parser only; parse_response turns it into a failed ParsedResponse."""

    def __init__(self, error: ParseError, message: str, thought: str | None = None, content: str = ""):
        super().__init__(message)
        self.error, self.message, self.thought, self.content = error, message, thought, content


def _check_outside(text: str, where: str, thought: str | None = None, content: str = "") -> None:
    """Only whitespace may surround the two blocks; a tag there means the blocks are out of order."""
    token = _SPECIAL.search(text)
    if token:
        raise _Unusable(ParseError.MISPLACED_TAGS, f"unexpected {token.group()} {where}", thought, content)
    if text.strip():
        raise _Unusable(ParseError.STRAY_TEXT, f"text {where}: {text.strip()[:60]!r}", thought, content)


def _locate_blocks(text: str) -> tuple[str, str]:
    """The thought and the action text, checked for order, completeness and injected tokens."""
    if not text.strip():
        raise _Unusable(ParseError.EMPTY, "the output is empty")
    ts = text.find(THINK_START)
    if ts < 0:
        raise _Unusable(ParseError.MISSING_THINK, f"no {THINK_START} in the output")
    _check_outside(text[:ts], f"before {THINK_START}")
    te = text.find(THINK_END, ts)
    if te < 0:
        raise _Unusable(ParseError.TRUNCATED, f"the thought is never closed by {THINK_END}")
    thought = text[ts + len(THINK_START):te]
    token = _SPECIAL.search(thought)
    if token:
        raise _Unusable(ParseError.INJECTED_TOKEN, f"{token.group()} inside the thought")

    rest = text[te + len(THINK_END):]
    start = rest.find(ACTION_START)
    if start < 0:
        raise _Unusable(ParseError.MISSING_ACTION, f"no {ACTION_START} after the thought", thought)
    _check_outside(rest[:start], f"between {THINK_END} and {ACTION_START}", thought)
    end = rest.find(ACTION_END, start)
    content = rest[start + len(ACTION_START):end if end >= 0 else len(rest)].strip()
    if ACTION_START in content or (end >= 0 and ACTION_START in rest[end:]):
        raise _Unusable(ParseError.SEVERAL_ACTIONS, "more than one action block", thought, content)
    if end < 0:
        raise _Unusable(ParseError.TRUNCATED, f"the action is never closed by {ACTION_END}", thought, content)
    token = _SPECIAL.search(content)
    if token:
        raise _Unusable(ParseError.INJECTED_TOKEN, f"{token.group()} inside the action", thought, content)
    _check_outside(rest[end + len(ACTION_END):], f"after {ACTION_END}", thought, content)
    return thought, content


def _list_literal(content: str) -> list:
    """The action as one flat Python list literal; literal_eval gives quoting and number syntax for free."""
    if len(content) > MAX_ACTION_CHARS:
        raise _Unusable(ParseError.MALFORMED_ACTION, f"the action is {len(content)} characters long")
    if _SEVERAL.search(content):
        raise _Unusable(ParseError.SEVERAL_ACTIONS, "more than one action between the action tokens")
    try:
        value = ast.literal_eval(content)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        raise _Unusable(ParseError.MALFORMED_ACTION, f"not a list literal: {content[:60]!r}") from None
    if not isinstance(value, list):
        raise _Unusable(ParseError.MALFORMED_ACTION, f"expected a list, got {type(value).__name__}")
    if any(isinstance(v, (list, tuple)) for v in value):
        raise _Unusable(ParseError.SEVERAL_ACTIONS, "a list of actions instead of one action")
    return value


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _read_skill(content: str, skills: list[Skill] | None) -> tuple[int, str]:
    value = _list_literal(content)
    if len(value) != 2:
        raise _Unusable(ParseError.WRONG_ARITY, f"expected [action_id, 'action_name'], got {len(value)} values")
    skill_id, name = value
    if isinstance(skill_id, float):
        raise _Unusable(ParseError.NOT_INTEGER, f"the action id must be an integer, got {skill_id}")
    if not (_is_number(skill_id) and isinstance(name, str)):
        raise _Unusable(ParseError.MALFORMED_ACTION, "expected an integer id and a quoted action name")
    if skills is None:
        return skill_id, name
    violation = skill_violation(skill_id, name, skills)
    if violation:
        known_id = 0 <= skill_id < len(skills)
        raise _Unusable(ParseError.SKILL_MISMATCH if known_id else ParseError.UNKNOWN_SKILL, violation)
    return skill_id, skills[skill_id].name


def _read_vector(content: str) -> tuple[int, ...]:
    value = _list_literal(content)
    if len(value) != LOW_LEVEL_ARITY:
        raise _Unusable(ParseError.WRONG_ARITY,
                        f"expected {LOW_LEVEL_ARITY} values [X, Y, Z, Roll, Pitch, Yaw, Gripper], got {len(value)}")
    if not all(_is_number(v) for v in value):
        raise _Unusable(ParseError.MALFORMED_ACTION, "every value of the 7-D action must be a number")
    # Judged as written: "35.0" is already a float where the prompt asks for a discrete integer.
    for name, v in zip(LOW_LEVEL_FIELDS, value):
        if isinstance(v, float):
            raise _Unusable(ParseError.NOT_INTEGER, f"{name} must be an integer, got {v}")
    try:
        violation = low_level_violation(value)
    except OverflowError:  # an integer too large for a float is out of any range
        violation = "a value is far out of range"
    if violation:
        raise _Unusable(ParseError.OUT_OF_RANGE, violation)
    return tuple(value)


def _thought_fields(thought: str | None) -> dict:
    if thought is None:
        return {}
    fields = split_thought(thought)
    return dict(thought=thought.strip(), visual_description=fields.visual_description,
                reasoning_and_reflection=fields.reasoning_and_reflection, language_plan=fields.language_plan)


def _failure(why: _Unusable, thought: str | None, content: str) -> ParsedResponse:
    return ParsedResponse(ok=False, error=why.error, message=why.message, action_text=content,
                          **_thought_fields(thought))


def parse_response(text: str, level: str, skills: list[Skill] | None = None) -> ParsedResponse:
    """Read one model output. ``skills`` (high level) enables the skill-set check; without it only the
    ``[id, 'name']`` syntax is checked. Never raises on ``text``; raises ValueError on an unknown level."""
    if level not in (HIGH, LOW):
        raise ValueError(f"level must be {HIGH!r} or {LOW!r}, got {level!r}")
    try:
        thought, content = _locate_blocks(text)
    except _Unusable as why:
        return _failure(why, why.thought, why.content)
    try:
        action = _read_skill(content, skills) if level == HIGH else _read_vector(content)
    except _Unusable as why:
        return _failure(why, thought, content)

    if level == HIGH:
        return ParsedResponse(ok=True, kind=KIND_SKILL, skill_id=action[0], skill_name=action[1],
                              action_text=content, **_thought_fields(thought))
    return ParsedResponse(ok=True, kind=KIND_VECTOR, vector=action, action_text=content, **_thought_fields(thought))


def to_agent_action(parsed: ParsedResponse, episode_id: str, step: int, raw_text: str) -> AgentAction:
    """The message twin of a parse; an unusable output still becomes an action with parse_ok false."""
    return AgentAction(
        episode_id=episode_id, step=step, raw_text=raw_text, kind=parsed.kind,
        skill_id=parsed.skill_id if parsed.skill_id is not None else -1,
        skill_name=parsed.skill_name,
        vector=tuple(float(v) for v in parsed.vector) if parsed.vector else (0.0,) * LOW_LEVEL_ARITY,
        parse_ok=parsed.ok,
        parse_error="" if parsed.ok else f"{parsed.error}: {parsed.message}",
        visual_description=parsed.visual_description,
        reasoning_and_reflection=parsed.reasoning_and_reflection,
        language_plan=parsed.language_plan,
    )
