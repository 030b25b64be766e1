"""Sample files: what `era dataset build` writes, `era train epl --data` reads back unchanged, and a bad
line is refused naming the file, the line and the field."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from trainer.epl.sample import RAW, TRAJ_AUG, Sample, SampleFileError, read_samples, write_samples


def test_samples_survive_the_round_trip_images_included(tmp_path):
    pixels = np.random.default_rng(0).integers(0, 256, (6, 9, 3), dtype=np.uint8)
    data = {RAW: [Sample(RAW, "sys", "user", pixels, "resp", level="low", episode_id="e", step=3)],
            TRAJ_AUG: [Sample(TRAJ_AUG, "", "q", None, "a ünïcode", subtype="x", level="high", episode_id="f", step=0)]}
    assert write_samples(tmp_path / "new" / "s.jsonl", data) == 2   # its folder is made, as `--out` folders are
    back = read_samples(tmp_path / "new" / "s.jsonl")
    assert list(back) == [RAW, TRAJ_AUG] and np.array_equal(back[RAW][0].image, pixels)
    assert back[TRAJ_AUG][0] == data[TRAJ_AUG][0]
    assert [vars(s) | {"image": None} for s in back[RAW]] == [vars(s) | {"image": None} for s in data[RAW]]


GOOD = {"prior": "raw", "system": "", "user": "u", "image": None, "response": "r", "subtype": "", "level": "low",
        "episode_id": "e", "step": 0}


@pytest.mark.parametrize("line, message", [
    ("{oops", "not JSON"),
    (json.dumps({k: v for k, v in GOOD.items() if k != "response"}), "missing field 'response'"),
    (json.dumps(GOOD | {"step": "3"}), "field 'step' must be int"),
    (json.dumps(GOOD | {"image": "not-a-png"}), "field 'image' is not a base64 PNG"),
    (json.dumps(GOOD | {"reward": 1}), "unknown field 'reward'"),
])
def test_a_bad_line_is_refused_naming_file_line_and_field(tmp_path, line, message):
    path = tmp_path / "s.jsonl"
    path.write_text(json.dumps(GOOD) + "\n" + line + "\n")
    with pytest.raises(SampleFileError, match=re.escape(f"{path}:2: {message}")):
        read_samples(path)


def test_era_train_epl_names_a_bad_sample_file_in_one_line(tmp_path):
    path = tmp_path / "s.jsonl"
    path.write_text(json.dumps(GOOD | {"step": 1.5}) + "\n")
    run = subprocess.run([sys.executable, "-m", "trainer.commands.train", "--data", str(path), "--model", str(tmp_path),
                          "--out", str(tmp_path / "out"), "--curriculum", "raw"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2 and run.stderr.strip().splitlines()[-1] == \
        f"era train epl: error: {path}:1: field 'step' must be int, got 1.5"
    assert not (tmp_path / "out").exists()
