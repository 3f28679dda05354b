#!/usr/bin/env python3
"""The thesis's profile beside rade's on C1..C4 x P1..P4, bounded at 100%, 110% and 150% of
each instance's proven tightest (docs/study/tightest.csv), by agents, one run each: tries,
messages and seconds per mode, printed as the Markdown table of docs/performance.md.

    python3 scripts/thesis_vs_rade.py [RADE_BINARY] [--old OLD_BINARY] [--time-limit S]

With --old, rade's default profile is also run by OLD_BINARY (the commit before), for the
before/after columns. Needs only Python 3 and a release build of rade.
"""
import csv
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(binary, args, limit):
    t0 = time.monotonic()
    p = subprocess.run([binary, "allocate", "--json", "--time-limit", str(limit)] + args,
                       capture_output=True, text=True)
    wall = time.monotonic() - t0
    try:
        d = json.loads(p.stdout.splitlines()[0])
    except (IndexError, json.JSONDecodeError):
        return {"status": f"exit {p.returncode}", "wall": wall}
    msgs = d.get("messages") or {}
    total = sum(v for k, v in msgs.items() if k != "local")
    status = "ok" if d.get("complete_search", True) else "time limit"
    if p.returncode == 3:
        status = "time limit"
    return {
        "status": status,
        "allocated": d.get("allocated"),
        "makespan": d.get("expected_execution_time"),
        "tries": d["search"]["tries"],
        "backjumps": d["search"]["backjumps"],
        "messages": total,
        "constraint": msgs.get("constraint", 0),
        "awcs": d.get("awcs_invocations", 0),
        "wall": wall,
    }


def main():
    argv = sys.argv[1:]
    limit = 20.0
    old = None
    if "--time-limit" in argv:
        i = argv.index("--time-limit")
        limit = float(argv[i + 1])
        del argv[i:i + 2]
    if "--old" in argv:
        i = argv.index("--old")
        old = argv[i + 1]
        del argv[i:i + 2]
    binary = argv[0] if argv else os.path.join(ROOT, "target/release/rade")
    tight = {r["instance"]: int(r["expected_execution_time"])
             for r in csv.DictReader(open(os.path.join(ROOT, "docs/study/tightest.csv")))}
    def cells(r):
        if r is None:
            return "–"
        if "tries" not in r:
            return r["status"]
        return (f'{r["tries"]} / {r["messages"]} / {r["wall"]:.2f}'
                + ("" if r["status"] == "ok" else f' ({r["status"]})')
                + ("" if r.get("allocated") or r["status"] != "ok" else " none"))
    head = "| instance | bound (%) | rade: tries / msgs / s |"
    if old:
        head += " rade before: tries / msgs / s |"
    head += " thesis: tries / msgs / s | thesis backjumps / AWCS / constraint msgs | s ratio thesis/rade |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for x in range(1, 5):
        for y in range(1, 5):
            inst = f"C{x}-P{y}"
            t = tight[inst]
            for pct in (100, 110, 150):
                b = round(t * pct / 100)
                f = os.path.join(ROOT, "platforms/data/carrier", f"{inst}.json")
                base = ["--instance", f, "--bound", str(b)]
                rade = run(binary, base + ["--strategy", "marginal-cost", "--order", "bids"], limit)
                before = run(old, base + ["--strategy", "marginal-cost", "--order", "bids"], limit) if old else None
                thesis = run(binary, base + ["--profile", "thesis"], limit)
                row = f"| {inst} | {b} ({pct}%) | {cells(rade)} |"
                if old:
                    row += f" {cells(before)} |"
                ratio = thesis["wall"] / rade["wall"] if rade.get("wall") else float("nan")
                extra = ("–" if "tries" not in thesis else
                         f'{thesis["backjumps"]} / {thesis["awcs"]} / {thesis["constraint"]}')
                row += f" {cells(thesis)} | {extra} | {ratio:.0f}x |"
                print(row, flush=True)


if __name__ == "__main__":
    main()
