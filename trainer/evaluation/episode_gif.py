"""An episode as the agent saw it: each camera frame, enlarged, with the action it chose and its thought
written underneath, one GIF frame per turn. What a researcher looks at first when a success rate moves."""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from era_ros.agent_framework.response import parse_response
from era_ros.contract import convert
from era_ros.contract.messages import HIGH, KIND_SKILL, LOW
from era_ros.graph.episode_client import EpisodeResult

SIDE = 320           # enlarged frame side in pixels
TEXT_LINES = 9       # caption height in lines
FONT_SIZE = 12
SECONDS_PER_TURN = 1.2


def caption(step: int, action, final: EpisodeResult | None) -> list[str]:
    """The lines under one frame: the turn, its action (or why it had none) and the thought."""
    if final is not None:
        return [f"step {step}: episode over, " + ("success" if final.success else "no success"),
                final.instruction]
    if action is None:
        return [f"step {step}: no action received"]
    if not action.parse_ok:
        head = f"step {step}: unparsable ({action.parse_error})"
    elif action.kind == KIND_SKILL:
        head = f"step {step}: [{action.skill_id}, '{action.skill_name}']"
    else:
        head = f"step {step}: [{', '.join(f'{v:g}' for v in action.vector)}]"
    level = HIGH if action.kind == KIND_SKILL else LOW   # the thought is found alike at either level
    thought = parse_response(action.raw_text, level).thought or action.raw_text
    return [head, *textwrap.wrap(thought, 52)]


def render(image: np.ndarray, lines: list[str], font) -> Image.Image:
    frame = Image.new("RGB", (SIDE, SIDE + TEXT_LINES * (FONT_SIZE + 3) + 6), "white")
    frame.paste(Image.fromarray(image).resize((SIDE, SIDE), Image.NEAREST))
    draw = ImageDraw.Draw(frame)
    for i, line in enumerate(lines[:TEXT_LINES]):
        draw.text((4, SIDE + 3 + i * (FONT_SIZE + 3)), line, fill="black", font=font)
    return frame


def write_episode_gif(result: EpisodeResult, path: Path) -> Path:
    """The episode's kept frames (EpisodeClient.run_episode(keep_frames=True)) as an animated GIF."""
    if not result.frames:
        raise ValueError(f"episode {result.episode_id} kept no frames (run it with keep_frames=True)")
    font = ImageFont.load_default(size=FONT_SIZE)
    last = len(result.frames) - 1
    frames = [render(convert.msg_to_image(image), caption(step, action, result if step == last else None), font)
              for step, (image, action) in enumerate(result.frames)]
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(SECONDS_PER_TURN * 1000), loop=0)
    return path
