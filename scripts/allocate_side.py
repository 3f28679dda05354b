#!/usr/bin/env python3
"""rade allocate by agents (in charge, and --search delegator) vs --central (--improve 0: the same steps), side by side per instance, with the section 7.1 message counts. Generates C10/C50/C100-P4 into target/.

Run from anywhere after `cargo build --release -p rade`; prints a Markdown table
(docs/performance.md). Python 3, no dependencies."""
import os
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
import json, subprocess, time, sys
R=os.path.join(ROOT, "target/release/rade")
def run(args):
    t=time.time()
    p=subprocess.run(["/usr/bin/time","-f","%M",R]+args, capture_output=True, text=True)
    dt=time.time()-t
    mem=int(p.stderr.strip().splitlines()[-1])
    return json.loads(p.stdout), dt, mem
rows=[]
files=[os.path.join(ROOT, f"platforms/data/carrier/C{x}-P{y}.json") for x in (1,2,3,4) for y in (2,3,4)]
for x in (10, 50, 100):
    path = os.path.join(ROOT, f"target/C{x}-P4.json")
    with open(path, "w") as out:
        subprocess.run([R, "carrier", "generate", str(x), "4"], stdout=out, check=True)
    files.append(path)
extra=sys.argv[1:]
print("| instance | makespan (all) | central s | agents s | agents / central | agents MB | one delegator s | auction | delegation | constraint | lookup | local | auction (one delegator) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for f in files:
    c,tc,mc=run(["allocate","--json","--central","--improve","0","--instance",f]+extra)
    a,ta,ma=run(["allocate","--json","--improve","0","--instance",f]+extra)
    d,td,md=run(["allocate","--json","--improve","0","--search","delegator","--instance",f]+extra)
    assert c.get("expected_execution_time")==a.get("expected_execution_time")==d.get("expected_execution_time"), f
    m=a["messages"]
    print(f"| {a['instance']} | {a.get('expected_execution_time')} | {tc:.2f} | {ta:.2f} | {ta/tc:.1f}x | {ma/1024:.0f} | {td:.2f} | {m['auction']} | {m['delegation']} | {m['constraint']} | {m['lookup']} | {m['local']} | {d['messages']['auction']} |", flush=True)
