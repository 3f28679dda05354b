#!/bin/bash
# Side by side: `rade allocate --central --tightest --time-limit 60` on the 16 canonical
# instances, each binary in turn per instance (so both see the same machine state).
# Usage: scripts/allocate_tightest_side.sh OLD_RADE NEW_RADE [MODE]
#   MODE: central (default) or agents. INST="C3-P4 C4-P4" limits the instances.
# Prints per instance and binary: makespan, proven, search seconds, auctions, wall seconds.
# Build an older binary with: git worktree add /tmp/old REV && (cd /tmp/old &&
#   CARGO_TARGET_DIR=/tmp/old-target cargo build --release -p rade).
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
MODE=${3:-central}
for name in ${INST:-C1-P1 C1-P2 C1-P3 C1-P4 C2-P1 C2-P2 C2-P3 C2-P4 C3-P1 C3-P2 C3-P3 C3-P4 C4-P1 C4-P2 C4-P3 C4-P4}; do
  line="$name"
  for bin in "$1" "$2"; do
    extra=""; [ "$MODE" = central ] && extra="--central"
    s0=$(date +%s.%N)
    out=$(timeout 200 "$bin" allocate --instance "$ROOT/platforms/data/carrier/$name.json" $extra --tightest --time-limit 60 --json 2>/dev/null)
    s1=$(date +%s.%N)
    r=$(echo "$out" | python3 -c "
import json,sys; r=json.load(sys.stdin); s=r['search']
print('%s %s %.2fs %d' % (r.get('expected_execution_time'), 'yes' if r.get('tightest_proven') else 'NO', s['seconds'], s['auctions']))")
    line="$line | $r wall $(python3 -c "print('%.2f'%($s1-$s0))")"
  done
  echo "$line"
done
