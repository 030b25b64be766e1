"""The folders the project writes open in a user's own script: plain transformers, no project code.

The script runs in a fresh interpreter, so nothing the test process imported (or registered with the
transformers Auto classes) can help it; it reports which project modules it ended up importing.
"""
import json
import subprocess
import sys

import numpy as np

from agent_node.policy import Prompt

SYSTEM, USER = "You are a robot arm.", "Pick up the red cube."

USER_SCRIPT = f"""
import json, sys

import numpy as np
import PIL.Image
import torch
from transformers import AutoModelForImageTextToText, AutoProcessor

def open_folder(folder):
    processor = AutoProcessor.from_pretrained(folder)
    model = AutoModelForImageTextToText.from_pretrained(folder).eval()
    messages = [{{"role": "system", "content": {SYSTEM!r}}},
                {{"role": "user", "content": [{{"type": "image"}}, {{"type": "text", "text": {USER!r}}}]}}]
    text = processor.apply_chat_template(messages, add_generation_prompt=True, tokenize=False)
    image = PIL.Image.fromarray(np.random.default_rng(0).integers(0, 256, (112, 112, 3), dtype=np.uint8))
    inputs = processor(images=[image], text=[text], return_tensors="pt")
    with torch.no_grad():
        out = model.generate(**inputs, max_new_tokens=4, do_sample=False)
    project = sorted({{m.split(".")[0] for m in sys.modules}} & {{"agent_node", "era_ros", "sim_node", "trainer"}})
    return {{
        "model": type(model).__name__,
        "pixel_values": list(inputs["pixel_values"].shape),
        "image_grid_thw": inputs["image_grid_thw"].tolist(),
        "merge_size": processor.image_processor.merge_size,
        "image_tokens": int((inputs["input_ids"] == model.config.image_token_id).sum()),
        "input_ids": inputs["input_ids"][0].tolist(),
        "generated": out.shape[1] - inputs["input_ids"].shape[1],
        "project_modules": project,
    }}

print(json.dumps([open_folder(folder) for folder in sys.argv[1:]]))
"""


def run_user_script(folders, tmp_path) -> list[dict]:
    done = subprocess.run([sys.executable, "-c", USER_SCRIPT, *map(str, folders)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_plain_transformers_opens_the_folders(tiny_model_dir, tiny_policy, tmp_path):
    """A folder from `era model init`, and one the backend saved (as training does after EPL or PPO), in
    one fresh interpreter (its imports are most of the test's time)."""
    tiny_policy.save_pretrained(tmp_path / "saved")
    image = np.random.default_rng(0).integers(0, 256, (112, 112, 3), dtype=np.uint8)
    expected_ids = tiny_policy.build_inputs(Prompt(SYSTEM, USER, image))["input_ids"][0].tolist()
    for name, seen in zip(("init", "saved"), run_user_script([tiny_model_dir, tmp_path / "saved"], tmp_path)):
        assert seen["project_modules"] == [], name
        assert seen["model"] == "Qwen2_5_VLForConditionalGeneration", name
        (t, h, w), = seen["image_grid_thw"]
        assert seen["pixel_values"][0] == t * h * w, name   # one row per 14 px patch
        assert seen["image_tokens"] == t * h * w // seen["merge_size"] ** 2 > 0, name
        assert 0 < seen["generated"] <= 4, name
        # The user's script and the backend turn the same conversation into the same model input.
        assert seen["input_ids"] == expected_ids, name
