#!/usr/bin/env python3
"""Unbounded quality: the thesis's marginal cost, the portfolio, and the default (portfolio + 1 s improvement) by agents and --central, against the tightest makespans.

Run from anywhere after `cargo build --release -p rade`; prints a Markdown table
(docs/performance.md). Python 3, no dependencies."""
import os
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
import json, subprocess
R=os.path.join(ROOT, "target/release/rade")
tight={"C1-P2":146,"C1-P3":136,"C1-P4":122,"C2-P2":220,"C2-P3":181,"C2-P4":155,"C3-P2":335,"C3-P3":231,"C3-P4":189,"C4-P2":449,"C4-P3":306,"C4-P4":226}
def mk(args):
    p=subprocess.run([R,"allocate","--json"]+args,capture_output=True,text=True)
    d=json.loads(p.stdout); return d.get("expected_execution_time"), d["search"]["seconds"]
print("| instance | marginal-cost (thesis) | portfolio (--improve 0) | default, agents | default, --central | tightest | portfolio / tightest | agents / tightest | central / tightest |")
print("|---|---|---|---|---|---|---|---|---|")
for x in (1,2,3,4):
  for y in (2,3,4):
    n=f"C{x}-P{y}"; f=os.path.join(ROOT, f"platforms/data/carrier/{n}.json")
    mc,_=mk(["--central","--strategy","marginal-cost","--improve","0","--instance",f])
    pf,_=mk(["--central","--improve","0","--instance",f])
    ag,ta=mk(["--instance",f])
    ce,tc=mk(["--central","--instance",f])
    t=tight[n]; star=""
    print(f"| {n} | {mc} | {pf} | {ag} ({ta:.2f} s) | {ce} ({tc:.2f} s) | {t}{star} | {pf/t:.2f} | {ag/t:.2f} | {ce/t:.2f} |", flush=True)
