#!/usr/bin/env bash
# Does EPL teach the skill? Many demonstrations (with repaired mistakes) plus the environment-anchored pool,
# EPL of a fresh xs model, then the agent node through the graph on held-out evaluation episodes and on
# demonstrated ones (issue 12). Every step is an `era` command; a finished step is not rerun.
#
#   experiments/epl_heldout.sh LEVEL OUT [DEMOS] [POOL] [STEPS] [BUDGET_S] [CURRICULUM] [EPOCHS] [SEED]
#   experiments/epl_heldout.sh high runs/epl_high 150 300 1600 2400 env_anc+traj_aug 1,6 0
#
# POOL: task plans (high) or fresh scenes (low) for the environment-anchored priors, drawn from training
# episodes after the demonstrated ones. ERA=path/to/era picks another entry point; EPL_ARGS adds flags to
# `era train epl` (EPL_ARGS=--no-freeze-vision trains the vision tower).
set -euo pipefail
level=$1 out=$2 demos=${3:-150} pool=${4:-300} steps=${5:-1600} budget=${6:-2400}
curriculum=${7:-env_anc+traj_aug} epochs=${8:-1,6} seed=${9:-0}
era=${ERA:-.venv/bin/era}
mkdir -p "$out"
stamp() { echo "[$(date +%T)] $*"; }

if [ ! -f "$out/demos/metadata.yaml" ]; then
  stamp "collect $demos demonstrations"
  $era collect --suite "$level" --subsets base --episodes "$demos" --split train --mistake-rate 0.1 \
    -o "$out/demos" --namespace /exp_collect
fi
if [ "$level" = high ]; then
  [ -f "$out/plans.jsonl" ] || { stamp "plan $pool episodes"; $era sim plans -o "$out/plans.jsonl" \
    --episodes "$pool" --first-index "$demos" --subsets base; }
  pool_args=(--plans "$out/plans.jsonl")
else
  [ -f "$out/scenes/metadata.yaml" ] || { stamp "reset $pool scenes"; $era collect --suite low --subsets base \
    --episodes "$pool" --split train --first-index "$demos" --resets-only -o "$out/scenes" --namespace /exp_scenes; }
  pool_args=()
fi
bags=("$out/demos")
[ "$level" = low ] && bags+=("$out/scenes")
[ -d "$out/init" ] || $era model init "$out/init" --size xs --seed "$seed"
if [ ! -f "$out/epl/config.json" ]; then
  stamp "EPL $curriculum"
  $era train epl --bags "${bags[@]}" "${pool_args[@]}" --model "$out/init" --out "$out/epl" \
    --curriculum "$curriculum" --epochs "$epochs" --lr 3e-3 --max-steps "$steps" --time-budget-s "$budget" \
    --seed "$seed" --save-interval 0 --no-progress ${EPL_ARGS:-} --json | tee "$out/epl.log"
fi
[ -f "$out/heldout/result.json" ] || { stamp "evaluate held-out"; $era eval --model "$out/epl" --suite "$level" \
  --subsets base --episodes 20 --split eval --out "$out/heldout"; }
[ -f "$out/demonstrated/result.json" ] || { stamp "evaluate demonstrated"; $era eval --model "$out/epl" \
  --suite "$level" --subsets base --episodes 10 --split train --out "$out/demonstrated"; }
stamp done
