#!/usr/bin/env bash
# The GPU check of issue 47: the Qwen2.5-VL-3B-shaped model (36 layers on a GPU, random, bf16) through EPL
# steps, a rollout batch and PPO updates, with seconds, rates and the allocator's peak per phase
# (scripts/gpu_check.py). Sized for <= 10 minutes on one 80 GB GPU; the figures go to docs/scale.md with the
# card that gave them. Usage: scripts/gpu_check.sh [gpu_check.py flags], PY=python to use another interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
exec timeout 600 "$PY" scripts/gpu_check.py "$@"
