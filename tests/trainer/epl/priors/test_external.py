"""External-knowledge samples from local files: formatting, malformed rows, the English part and the limit."""
from __future__ import annotations

import base64
import io
import json

import numpy as np
import pytest
from PIL import Image

from era_ros.contract.messages import HIGH, LOW
from trainer.epl.priors.external import OPENO1, SPACETHINKER, ExternalDataError, load_external
from trainer.epl.sample import EXTERNAL


def _png_b64() -> str:
    buf = io.BytesIO()
    Image.fromarray(np.full((4, 6, 3), 200, np.uint8)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode()


def test_external_loader_formats_rows_and_skips_malformed_ones(tmp_path):
    path = tmp_path / "mix.jsonl"
    rows = [json.dumps({"instruction": "How many primes are below 10?", "output": "<Thought>2, 3, 5, 7</Thought><Output>4</Output>"}),
            "{not json",
            json.dumps({"images": [{"bytes": _png_b64(), "path": None}],
                        "messages": [{"role": "system", "content": [{"type": "text", "text": "ignored"}]},
                                     {"role": "user", "content": [{"type": "image"}, {"type": "text", "text": "How far is the cup?"}]},
                                     {"role": "assistant", "content": [{"type": "text", "text": "<think>near</think><answer>1 m</answer>"}]}]}),
            json.dumps({"question": "wrong shape"})]
    path.write_text("\n".join(rows) + "\n")
    errors = []
    openo1, space = load_external([path], errors=errors)
    assert (openo1.prior, openo1.subtype, openo1.level, openo1.image) == (EXTERNAL, OPENO1, HIGH, None)
    assert openo1.user == ("## You are a robot who is great at reasoning. Given a instruction, you must generate a "
                           "thought process and then an output.\n\nQuestion: How many primes are below 10?")
    assert openo1.response == "<Thought>2, 3, 5, 7</Thought><Output>4</Output>"
    assert (space.subtype, space.level, space.image.shape) == (SPACETHINKER, LOW, (4, 6, 3))
    assert space.user == ("## You are a robot who is great at spatial reasoning. Given a instruction, you must "
                          "generate a thought process and then an output.\nQuestion: How far is the cup?")
    assert space.response == "<think>near</think><answer>1 m</answer>"
    assert [e.split(": skipped")[0] for e in errors] == [f"{path}:2", f"{path}:4"]
    parquet = tmp_path / "data.parquet"
    parquet.write_bytes(b"PAR1")
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        with pytest.raises(ExternalDataError, match=r"data\.parquet.*pyarrow"):
            load_external([parquet])


def test_external_rows_are_the_english_part_and_at_most_the_limit(tmp_path):
    from trainer.epl.priors.external import ExternalConfig

    path = tmp_path / "openo1.jsonl"
    english = [{"instruction": f"What is {i} + {i}?", "output": f"{2 * i}"} for i in range(5)]
    chinese = [{"instruction": "三加四等于几？", "output": "7"}, {"instruction": "What is 3 + 4?", "output": "答案是 7"}]
    path.write_text("\n".join(json.dumps(r) for r in english[:3] + chinese + english[3:]) + "\n")
    errors = []
    kept = load_external([path], ExternalConfig(limit=4), errors=errors)
    assert len(kept) == 4 and {s.response for s in kept} < {r["output"] for r in english}
    assert errors == [f"{path}: 2 non-English row(s) left out (english_only)"]
    assert len(load_external([path], ExternalConfig(limit=0, english_only=False), errors=[])) == 7
    assert ExternalConfig().limit == 10_000     # the paper's draw from OpenO1-SFT
