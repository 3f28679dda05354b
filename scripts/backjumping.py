#!/usr/bin/env python3
"""Chronological backtracking, conflict-directed backjumping and Search Upwards/Downwards
side by side, by the search alone, on C1..C4 x P1..P4 at the tightest - 1, the tightest and
110% (docs/study/tightest.csv), with and without rade's pruning: tries, backjumps, seconds,
printed as a Markdown table (docs/performance.md, issue 26).

    python3 scripts/backjumping.py [RADE_BINARY]
"""
import csv, json, os, subprocess, sys, time
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
B = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target/release/rade")
tight={r['instance']:int(r['expected_execution_time']) for r in csv.DictReader(open(os.path.join(ROOT, 'docs/study/tightest.csv')))}
print("| instance | bound | prune | chronological: tries / s | backjumping: tries / backjumps / s | search-up-down: tries / backjumps / s |")
print("|---|---|---|---|---|---|")
for x in range(1,5):
  for y in range(1,5):
    inst=f"C{x}-P{y}"; t=tight[inst]
    for b,label in ((t-1,"tightest - 1"),(t,"tightest"),(round(t*1.1),"110%")):
      for prune in ("none","all"):
        cells=[]
        for bt in ("chronological","backjumping","search-up-down"):
          t0=time.monotonic()
          p=subprocess.run([B,"allocate","--central","--json","--instance",os.path.join(ROOT, "platforms/data/carrier", f"{inst}.json"),"--bound",str(b),"--strategy","marginal-cost","--order","bids","--prune",prune,"--backtracking",bt,"--time-limit","10"],capture_output=True,text=True)
          w=time.monotonic()-t0
          try:
            d=json.loads(p.stdout.splitlines()[0]); s=d['search']
            st="" if d.get('complete_search',True) else " (limit)"
            cells.append(f"{s['tries']} / {s['backjumps']} / {w:.2f}{st}" if bt!="chronological" else f"{s['tries']} / {w:.2f}{st}")
          except Exception:
            cells.append(f"exit {p.returncode}")
        print(f"| {inst} | {b} ({label}) | {prune} | "+" | ".join(cells)+" |", flush=True)
