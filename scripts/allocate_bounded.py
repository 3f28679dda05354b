#!/usr/bin/env python3
"""Bounded: --tightest --time-limit 60, --central and by agents (in charge, the default; and
--search delegator), per canonical instance.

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
print("| instance | tightest | proven | central s | agents s | agents / central | one delegator s | auctions | auction msgs (agents) | subtrees, activations |")
print("|---|---|---|---|---|---|---|---|---|---|")
for x in (1,2,3,4):
  for y in (1,2,3,4):
    f=os.path.join(ROOT, f"platforms/data/carrier/C{x}-P{y}.json")
    c,tc=run(["allocate","--json","--central","--tightest","--time-limit","60","--instance",f])
    a,ta=run(["allocate","--json","--tightest","--time-limit","60","--instance",f])
    d,td=run(["allocate","--json","--tightest","--time-limit","60","--search","delegator","--instance",f])
    mk=lambda d: d.get("expected_execution_time")
    pr=lambda d: "yes" if d.get("tightest_proven") else "**no**"
    same = "" if (mk(c),pr(c))==(mk(a),pr(a)) else f" (agents: {mk(a)} {pr(a)})"
    if (mk(d),pr(d))!=(mk(c),pr(c)): same += f" (one delegator: {mk(d)} {pr(d)})"
    sa=a['search']
    print(f"| C{x}-P{y} | {mk(c)}{same} | {pr(c)} | {tc:.2f} | {ta:.2f} | {ta/max(tc,1e-3):.1f}x | {td:.2f} | {c['search']['auctions']} | {a['messages']['auction']} | {sa['subtree_delegations']}, {sa['activations']} |", flush=True)
