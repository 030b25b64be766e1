"""Nothing is downloaded at run time: models are read from local folders only, never from the Hugging Face
hub. The hub library reads HF_HUB_OFFLINE once, when it is first imported, so `stay_offline()` runs before
anything imports transformers: first thing in the `era` command, in the agent node's program and in the
torchrun entry of `era train epl`. Child processes inherit the setting."""
from __future__ import annotations

import os


def stay_offline() -> None:
    """Turn the hub off for this process and its children, unless the user has set it either way."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
