"""A rosbags typestore that knows era_msgs, built from the very .msg files rosidl compiled.

Registering the installed definitions (not a hand-written copy) keeps bag type hashes equal to the ones
the live graph uses, so bags recorded from DDS and bags written offline are interchangeable.
"""
from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

PACKAGE = "era_msgs"


def msgs_share_dir() -> Path:
    """Where era_msgs' msg/ and srv/ folders are: the venv prefix, then AMENT_PREFIX_PATH, then the repo."""
    candidates = [Path(sys.prefix) / "share" / PACKAGE]
    candidates += [Path(p) / "share" / PACKAGE for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates.append(Path(__file__).resolve().parents[1] / "msgs")
    for c in candidates:
        if (c / "msg").is_dir():
            return c
    raise FileNotFoundError(f"no {PACKAGE} message definitions in any of: {', '.join(map(str, candidates))}")


def era_msg_definitions() -> dict[str, str]:
    """Type name (era_msgs/msg/Observation) -> .msg text, for every message of the package."""
    msg_dir = msgs_share_dir() / "msg"
    return {f"{PACKAGE}/msg/{p.stem}": p.read_text() for p in sorted(msg_dir.glob("*.msg"))}


@functools.cache
def typestore():
    """The ROS 2 jazzy typestore plus era_msgs (cached: building it parses every definition)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in era_msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
