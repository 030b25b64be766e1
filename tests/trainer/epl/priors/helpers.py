"""What several prior tests read their samples with."""
import re

from era_ros.agent_framework.response import ACTION_END, ACTION_START, THINK_END, THINK_START

# A trajectory-augmented response, field by field.
AUGMENTED = re.compile(re.escape(THINK_START) + r"visual_description: (.*) reasoning_and_reflection: (.*) "
                       r"language_plan: (.*)" + re.escape(THINK_END + ACTION_START) + r"(.*)" + re.escape(ACTION_END),
                       re.DOTALL)


def by_episode(samples) -> dict[str, list]:
    out = {}
    for s in samples:
        out.setdefault(s.episode_id, []).append(s)
    return out
