#!/usr/bin/env python3
"""Bounded: --tightest --time-limit 60, --central and by agents, per canonical instance.

Run from anywhere after `cargo build --release -p rade`; prints a Markdown table
(docs/performance.md). Python 3, no dependencies."""
import os
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
import json, subprocess, time
R=os.path.join(ROOT, "target/release/rade")
def run(args):
    t=time.time()
    p=subprocess.run([R]+args, capture_output=True, text=True)
    return json.loads(p.stdout), time.time()-t
print("| instance | tightest | proven | central s | agents s | agents / central | auctions | auction msgs (agents) |")
print("|---|---|---|---|---|---|---|---|")
for x in (1,2,3,4):
  for y in (1,2,3,4):
    f=os.path.join(ROOT, f"platforms/data/carrier/C{x}-P{y}.json")
    c,tc=run(["allocate","--json","--central","--tightest","--time-limit","60","--instance",f])
    a,ta=run(["allocate","--json","--tightest","--time-limit","60","--instance",f])
    mk=lambda d: d.get("expected_execution_time")
    pr=lambda d: "yes" if d.get("tightest_proven") else "**no**"
    same = "" if (mk(c),pr(c))==(mk(a),pr(a)) else f" (agents: {mk(a)} {pr(a)})"
    print(f"| C{x}-P{y} | {mk(c)}{same} | {pr(c)} | {tc:.2f} | {ta:.2f} | {ta/max(tc,1e-3):.1f}x | {c['search']['auctions']} | {a['messages']['auction']} |", flush=True)
