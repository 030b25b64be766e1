"""External-knowledge priors: general reasoning (OpenO1-SFT, for the high level) and spatial reasoning
(SpaceThinker, for the low level) from local files, wrapped in the paper's appendix prompt.

Nothing is downloaded: the user points at JSONL (or, with pyarrow installed, parquet) exports of the
datasets. A row is recognised by its shape, OpenO1-SFT's {instruction, output} or SpaceThinker's {images,
messages}; a row that is neither, or whose parts are unusable, is reported with its file and line and
skipped, so one bad row never costs the rest of a large file.
"""
from __future__ import annotations

import base64
import io
import json
import random
import re
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from era_ros.contract.messages import HIGH, LOW
from trainer.epl.sample import EXTERNAL, Sample

OPENO1 = "openo1_sft"
SPACETHINKER = "spacethinker"
# The appendix "External Knowledge Prior Dataset" prompts; OpenO1's has a blank line before the question,
# SpaceThinker's a line break, as printed.
OPENO1_PROMPT = ("## You are a robot who is great at reasoning. Given a instruction, you must generate a thought "
                 "process and then an output.\n\nQuestion: {question}")
SPACETHINKER_PROMPT = ("## You are a robot who is great at spatial reasoning. Given a instruction, you must generate "
                       "a thought process and then an output.\nQuestion: {question}")


class ExternalDataError(RuntimeError):
    """A file that cannot be read at all; the message names it."""


class _BadRow(ValueError):
    pass


@dataclass
class ExternalConfig:
    limit: int = field(default=10_000, metadata={
        "help": "keep at most this many rows per file, drawn at random (the paper samples 10,000 from "
                "OpenO1-SFT's English part); 0 keeps all"})
    english_only: bool = field(default=True, metadata={
        "help": "skip rows whose question or answer holds CJK characters (OpenO1-SFT mixes Chinese and English "
                "rows; the paper samples the English part) before the draw"})
    seed: int = field(default=0, metadata={"help": "seed of that draw"})


# Han, kana and hangul: what marks a row of OpenO1-SFT's non-English (mostly Chinese) part.
_CJK = re.compile("[\u3040-\u30ff\u3400-\u4dbf\u4e00-\u9fff\uac00-\ud7af\uf900-\ufaff]")


def is_english(sample: Sample) -> bool:
    return not (_CJK.search(sample.user) or _CJK.search(sample.response))


def _text(content) -> str:
    """A chat message's text: a plain string, or the text parts of a list of typed parts."""
    if isinstance(content, str):
        return content
    if isinstance(content, list):
        return "".join(p.get("text") or "" for p in content if isinstance(p, dict) and p.get("type") == "text")
    raise _BadRow(f"message content is a {type(content).__name__}, not text")


def _image(entry, folder: Path) -> np.ndarray:
    """One SpaceThinker image: a path (relative to the file), or a {bytes | path} record as the
    Hugging Face Image feature stores it (bytes base64-encoded in JSON)."""
    from PIL import Image

    if isinstance(entry, str):
        entry = {"path": entry}
    if not isinstance(entry, dict):
        raise _BadRow(f"an image is a {type(entry).__name__}")
    data = entry.get("bytes")
    try:
        if data:
            raw = base64.b64decode(data, validate=True) if isinstance(data, str) else bytes(data)
            img = Image.open(io.BytesIO(raw))
        elif entry.get("path"):
            img = Image.open(folder / entry["path"])
        else:
            raise _BadRow("an image has neither bytes nor a path")
        return np.asarray(img.convert("RGB"), dtype=np.uint8)
    except (OSError, ValueError) as exc:
        raise _BadRow(f"unreadable image: {exc}") from None


def to_sample(row, folder: Path) -> Sample:
    if not isinstance(row, dict):
        raise _BadRow(f"a row must be an object, got {type(row).__name__}")
    if "messages" in row:
        messages = row["messages"]
        if not isinstance(messages, list) or not all(isinstance(m, dict) for m in messages):
            raise _BadRow("'messages' must be a list of {role, content} objects")
        question = next((_text(m.get("content")) for m in messages if m.get("role") == "user"), "")
        answer = next((_text(m.get("content")) for m in messages if m.get("role") == "assistant"), "")
        if not question.strip() or not answer.strip():
            raise _BadRow("SpaceThinker row without a user question and an assistant answer")
        images = row.get("images") or []
        if not isinstance(images, list):
            images = [images]
        image = _image(images[0], folder) if images else None
        return Sample(prior=EXTERNAL, system="", user=SPACETHINKER_PROMPT.format(question=question.strip()),
                      image=image, response=answer.strip(), subtype=SPACETHINKER, level=LOW)
    if "instruction" in row and "output" in row:
        question, answer = row["instruction"], row["output"]
        if not (isinstance(question, str) and isinstance(answer, str) and question.strip() and answer.strip()):
            raise _BadRow("OpenO1-SFT row whose instruction or output is not a non-empty string")
        return Sample(prior=EXTERNAL, system="", user=OPENO1_PROMPT.format(question=question.strip()), image=None,
                      response=answer.strip(), subtype=OPENO1, level=HIGH)
    raise _BadRow(f"neither OpenO1-SFT (instruction, output) nor SpaceThinker (images, messages); keys: "
                  f"{sorted(row)[:8]}")


def _rows(path: Path) -> Iterator[tuple[int, object]]:
    """(line or row number, decoded row); a JSON syntax error becomes a _BadRow for that line."""
    if path.suffix == ".parquet":
        try:
            import pyarrow.parquet as pq
        except ImportError:
            raise ExternalDataError(f"{path}: reading parquet needs pyarrow, which is not installed "
                                    "(install it, or export the file to JSONL)") from None
        try:
            table = pq.read_table(path)
        except Exception as exc:  # pyarrow raises its own error types for damaged files
            raise ExternalDataError(f"{path}: cannot read parquet: {exc}") from exc
        for i, row in enumerate(table.to_pylist(), start=1):
            yield i, row
        return
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ExternalDataError(f"{path}: cannot read: {exc}") from exc
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            yield i, json.loads(line)
        except json.JSONDecodeError as exc:
            yield i, _BadRow(f"not JSON: {exc.msg}")


def load_external(paths: Iterable[str | Path], config: ExternalConfig | None = None,
                  errors: list[str] | None = None) -> list[Sample]:
    """Samples of every readable row; each skipped row is reported as 'file:line: why' to ``errors``
    (else stderr). A file that cannot be opened at all raises ExternalDataError."""
    config = config or ExternalConfig()
    samples = []

    def tell(kind: str, message: str) -> None:
        if errors is None:
            print(f"{kind}: {message}", file=sys.stderr)
        else:
            errors.append(message)

    for path in map(Path, paths):
        if not path.is_file():
            raise ExternalDataError(f"{path}: no such file")
        good = []
        for line, row in _rows(path):
            try:
                if isinstance(row, _BadRow):
                    raise row
                good.append(to_sample(row, path.parent))
            except _BadRow as why:
                tell("warning", f"{path}:{line}: skipped: {why}")
        if config.english_only:
            english = [s for s in good if is_english(s)]
            if len(english) < len(good):
                tell("note", f"{path}: {len(good) - len(english)} non-English row(s) left out (english_only)")
            good = english
        if config.limit and len(good) > config.limit:
            good = random.Random(f"{config.seed}/{path.name}").sample(good, config.limit)
        for s in good:
            s.episode_id = path.name
        samples += good
    return samples
