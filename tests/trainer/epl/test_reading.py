"""The reading corpus: every response is read out of its own prompt, and `era train reading` trains on it."""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from trainer.epl.reading import KINDS, reading_samples
from trainer.epl.sample import READING

ROOT = Path(__file__).resolve().parents[3]


def numbers(text: str) -> list[int]:
    return [int(n) for n in re.findall(r"\d+", text)]


def test_corpus_is_deterministic_text_only_and_has_every_kind():
    a, b = reading_samples(300, seed=3), reading_samples(300, seed=3)
    assert [(s.user, s.response) for s in a] == [(s.user, s.response) for s in b]
    assert [s.user for s in reading_samples(20, seed=4)] != [s.user for s in a[:20]]
    assert {s.subtype for s in a} == {"numbered", "named", "history", "sentence"}
    assert all(s.prior == READING and s.image is None and s.system == "" for s in a)


def test_corpus_is_the_same_in_every_process():
    """Python salts string hashes per process, so a corpus that walked a set of strings would differ."""
    code = ("import hashlib; from trainer.epl.reading import KINDS, reading_samples; print(hashlib.sha256("
            "''.join(s.user + s.response for s in reading_samples(300, 3, tuple(KINDS))).encode()).hexdigest())")
    digests = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT,
                              env={**os.environ, "PYTHONHASHSEED": seed}).stdout for seed in ("1", "2")}
    assert len(digests) == 1, digests


def test_kinds_choose_the_samples_and_an_unknown_kind_is_named():
    lines = reading_samples(50, seed=1, kinds=("line",))
    assert {s.subtype for s in lines} == {"line"}
    for s in lines:   # one keyed line, its words all different: the copy never has to choose
        words = s.response.lower().removesuffix(".").split()
        assert len(s.user.splitlines()) == 2 and len(set(words)) == len(words), s
    with pytest.raises(ValueError, match="'poem'"):
        reading_samples(5, kinds=("line", "poem"))


def test_every_response_is_copied_from_its_prompt():
    for s in reading_samples(400, seed=5, kinds=tuple(KINDS)):
        question = s.user.splitlines()[-1]
        context = s.user[:-len(question)]
        if question.startswith("Which one is at"):
            # The key that holds the asked position: '"object 3": [..]' in a table, 'a <name> at [..]' in a sentence.
            position = str(numbers(question))
            assert (f'"{s.response}": {position}' in context
                    or f"a {s.response.removeprefix('the ')} at {position}" in context), s
        elif question.startswith("Repeat the "):   # the whole value of the named line, and nothing else
            key = question.removeprefix("Repeat the ").removesuffix(".")
            assert f"{key}: {s.response}\n" in context and s.response.endswith("."), s
        elif question.startswith("Which entry is "):   # the one entry of that name, id and all
            name = question.removeprefix("Which entry is '").removesuffix("'?")
            entries = re.findall(r"\[(\d+), '([^']+)'\]", context)
            assert [f"[{i}, '{n}']" for i, n in entries if n == name] == [s.response], s
            assert [int(i) for i, _ in entries] == list(range(len(entries))), s
        elif question == "List every position in order.":
            positions = [json.loads(f"[{p}]") for p in re.findall(r"\[([\d, ]+)\]", context)]
            assert json.loads(f"[{s.response}]") == positions, s
        else:
            assert s.response in context, s
            assert re.fullmatch(r"\[\d+(, \d+){2}\]|\[\d+(, \d+){6}\]", s.response), s


def test_era_train_reading_runs_the_loop_on_the_corpus(tmp_path):
    from agent_node.tiny_model import init_tiny_model

    model = init_tiny_model(tmp_path / "xs", size="xs", image_size=56, seed=0)
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "train", "reading", "--model", str(model), "--out",
                          str(tmp_path / "read"), "--samples", "64", "--max-steps", "3", "--batch-size", "8",
                          "--micro-batch-size", "8", "--no-progress", "--json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300,
                         env={**os.environ})
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["steps"] == 3 and result["samples"] == 24
    rows = (tmp_path / "read" / "loss.csv").read_text().splitlines()
    assert rows[1].split(",")[2] == READING and len(rows) == 4
    assert (tmp_path / "read" / "model.safetensors").exists()
