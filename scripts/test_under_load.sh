#!/usr/bin/env bash
# Run the default test suite N times in a row while BURNERS CPU-bound processes run beside it, to show
# the suite does not flake on a busy machine (DDS discovery and timing under load).
# Usage: scripts/test_under_load.sh [N=5] [BURNERS=2]; prints one line per run and a summary.
# The burners are started here and killed on exit, whatever happens.
set -uo pipefail
cd "$(dirname "$0")/.."
runs=${1:-5}
burners=${2:-2}
logdir=${LOGDIR:-.cache/test_under_load}
mkdir -p "$logdir"

pids=()
stop_burners() { for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done; wait 2>/dev/null; }
trap stop_burners EXIT
for _ in $(seq "$burners"); do
  python3 -c 'while 1: pass' &
  pids+=($!)
done

green=0
for i in $(seq "$runs"); do
  start=$(date +%s)
  # -v names each test as it ends, so a run stopped early still says which one failed; --durations says
  # where a loaded run's time went
  .venv/bin/python -m pytest -v --durations=25 -p no:cacheprovider > "$logdir/run$i.log" 2>&1
  code=$?
  wall=$(( $(date +%s) - start ))
  summary=$(tail -n 1 "$logdir/run$i.log")
  echo "run $i/$runs: exit $code, ${wall} s, $burners burners: $summary"
  [ "$code" -eq 0 ] && green=$((green + 1))
done
echo "$green/$runs green (logs in $logdir)"
[ "$green" -eq "$runs" ]
