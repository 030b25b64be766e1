"""One supervised example of Embodied Prior Learning: a prompt (system, user, optional image) and the
response the model should learn to produce. Every prior dataset builds these; the EPL trainer consumes
them without knowing which prior they came from (`prior` is kept for statistics and curricula).

Sample files (`era dataset build`, `era train epl --data`) are JSON lines with the image as a base64 PNG:
lossless, readable by anything, and, unlike a pickle, opening one cannot run code from it.
"""
from __future__ import annotations

import base64
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from era_ros.errors import InputError

# Prior names, as in the paper's Table "dataset statistics".
RAW = "raw"
TRAJ_AUG = "traj_aug"
ENV_ANCHORED = "env_anchored"
EXTERNAL = "external"
# Not an EPL prior: the synthetic corpus that stands in for the tiny model's language pretraining (trainer.epl.reading).
READING = "reading"


@dataclass
class Sample:
    prior: str                   # RAW | TRAJ_AUG | ENV_ANCHORED | EXTERNAL (| READING)
    system: str                  # system prompt ("" for none)
    user: str                    # user prompt text
    image: np.ndarray | None     # H x W x 3 uint8 rgb; None for text-only data (e.g. OpenO1-SFT)
    response: str                # the target; the SFT loss is on these tokens only
    subtype: str = ""            # e.g. "masked_action", "absolute_grounding"
    level: str = ""              # "high" | "low"
    episode_id: str = ""
    step: int = -1


class SampleFileError(InputError):
    """A sample file that cannot be read; the message names the file, the line and the field."""


_FIELDS = {f.name for f in fields(Sample)}
_TYPES = {"prior": str, "system": str, "user": str, "response": str, "subtype": str, "level": str,
          "episode_id": str, "step": int}


def _png(image: np.ndarray) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _unpng(text: str) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(text, validate=True))).convert("RGB"), dtype=np.uint8)


def write_samples(path: str | os.PathLike, data: Mapping[str, Sequence[Sample]]) -> int:
    """Write ``{prior: [Sample]}`` as one JSON line per sample (beside, then renamed: a reader never sees
    half a file); returns the number of samples."""
    path, count = Path(path), 0
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as out:
        for samples in data.values():
            for sample in samples:
                row = asdict(sample) | {"image": None if sample.image is None else _png(sample.image)}
                out.write(json.dumps(row, ensure_ascii=False) + "\n")
                count += 1
    tmp.replace(path)
    return count


def read_samples(path: str | os.PathLike) -> dict[str, list[Sample]]:
    """``{prior: [Sample]}`` of a file write_samples wrote. Any bad line stops the read, naming the file,
    the line and the field: training on part of a file would look like training on all of it."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SampleFileError(f"{path}: cannot read the sample file ({exc})") from exc
    data: dict[str, list[Sample]] = {}
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SampleFileError(f"{where}: not JSON ({exc.msg})") from None
        if not isinstance(row, dict):
            raise SampleFileError(f"{where}: a sample is a JSON object, got {type(row).__name__}")
        if unknown := sorted(set(row) - _FIELDS):
            raise SampleFileError(f"{where}: unknown field {unknown[0]!r}")
        for name, kind in _TYPES.items():
            if name in row and not (isinstance(row[name], kind) and not isinstance(row[name], bool)):
                raise SampleFileError(f"{where}: field {name!r} must be {kind.__name__}, got {row[name]!r:.40}")
        for name in ("prior", "user", "response"):
            if name not in row:
                raise SampleFileError(f"{where}: missing field {name!r}")
        image = row.get("image")
        if image is not None:
            try:
                image = _unpng(image)
            except (ValueError, TypeError, OSError):
                raise SampleFileError(f"{where}: field 'image' is not a base64 PNG") from None
        sample = Sample(**{**{k: v for k, v in row.items() if k != "image"}, "image": image,
                           "system": row.get("system", "")})
        data.setdefault(sample.prior, []).append(sample)
    return data
