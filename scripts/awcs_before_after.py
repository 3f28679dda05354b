#!/usr/bin/env python3
"""AWCS before and after: nine bounded carrier points in the thesis's profile (the DisCSP
check by AWCS after every step), each run by two rade binaries in the same run; prints the
Markdown table of docs/performance.md with the seconds' ratio and whether the AWCS counts,
messages and makespan are the same.

    python3 scripts/awcs_before_after.py OLD_BINARY NEW_BINARY
"""
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
B = os.path.join(ROOT, "platforms", "data", "carrier")
pts = [("C1-P2", 146), ("C1-P3", 150), ("C1-P4", 134), ("C1-P4", 146), ("C2-P2", 242), ("C2-P3", 199), ("C2-P4", 171), ("C3-P3", 254), ("C4-P4", 249)]
def run(binary, inst, bound):
    t = time.time()
    p = subprocess.run([binary, "allocate", "--json", "--instance", f"{B}/{inst}.json", "--bound", str(bound), "--profile", "thesis", "--time-limit", "120"], capture_output=True, text=True)
    dt = time.time() - t
    d = json.loads(p.stdout) if p.stdout.strip() else {}
    return dt, (d.get("expected_execution_time"), d.get("messages"), d.get("awcs_invocations"), d.get("stats", {}).get("tries"))
print("| instance | bound | AWCS invocations | constraint messages | before (s) | after (s) | ratio | same counts |")
print("|---|---|---|---|---|---|---|---|")
tot = [0, 0]
for inst, b in pts:
    a = run(sys.argv[1], inst, b)
    n = run(sys.argv[2], inst, b)
    tot[0] += a[0]; tot[1] += n[0]
    m = n[1][1] or {}
    print(f"| {inst} | {b} | {n[1][2]} | {m.get('constraint')} | {a[0]:.2f} | {n[0]:.2f} | {a[0]/n[0]:.1f}x | {'yes' if a[1] == n[1] else 'NO'} |", flush=True)
print(f"| all | | | | {tot[0]:.1f} | {tot[1]:.1f} | {tot[0]/tot[1]:.1f}x | |")
