#!/bin/sh
# Issue 14's repair figure, side by side in one run: C10-P4 allocated from scratch
# (`rade allocate --improve 0 --strategy lookahead`, the settings `rade execute` uses),
# executed without a fault, and executed losing one of its four UAVs half way (the lost platform and time are arguments; defaults P1 at 406, half of the
# planned 812). Prints each command's wall time and, for the repair, the time from the
# failure's arrival at the operator to the re-allocation accepted (repairs[0].took_ms).
# Usage: scripts/repair_side.sh [RUNS] [FAULT]  (after cargo build --release -p rade)
set -e
runs=${1:-3}
fault=${2:-lose:P1@406}
rade=${RADE:-target/release/rade}
inst=${TMPDIR:-/tmp}/C10-P4.json
"$rade" carrier generate 10 4 > "$inst"
ms() { python3 -c 'import time; print(int(time.time() * 1000))'; }
i=0
while [ "$i" -lt "$runs" ]; do
  t0=$(ms); "$rade" allocate --improve 0 --strategy lookahead --instance "$inst" > /dev/null; t1=$(ms)
  "$rade" execute --instance "$inst" --json > /dev/null; t2=$(ms)
  "$rade" execute --instance "$inst" --json --fault "$fault" > "$inst.repair"; t3=$(ms)
  took=$(python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); x=r["repairs"][0]; print(x["took_ms"], x["outcome"], len(x["reallocated"]), r["mission"], r["planned_makespan"], r["actual_makespan"])' "$inst.repair")
  echo "allocate $((t1 - t0)) ms | execute $((t2 - t1)) ms | execute with $fault $((t3 - t2)) ms | repair (took_ms outcome reallocated mission planned actual): $took"
  i=$((i + 1))
done
