#!/usr/bin/env python3
"""Runs two `rade` binaries side by side on carrier instances and compares their allocation
reports: the allocation (every elementary node's platform and times), the expected execution
time and every count (messages by kind, local CSP and AWCS invocations, search and agent
counters). Only wall time and peak memory may differ. Used to check that a change that
should not change behaviour does not (issue 23: `python3 scripts/compare_binaries.py OLD NEW`).

Exits 1 if any report differs, naming the instance, the settings and the fields.
"""
import json
import subprocess
import sys

IGNORED = {("peak_rss_kb",), ("search", "seconds")}


def flatten(value, path=()):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from flatten(v, path + (k,))
    else:
        yield path, value


def run(binary, args):
    out = subprocess.run([binary, "allocate", *args, "--json"], capture_output=True, text=True, timeout=600)
    if out.returncode not in (0, 1):
        raise SystemExit(f"{binary} {' '.join(args)}: exit {out.returncode}: {out.stderr[-500:]}")
    return json.loads(out.stdout)


def differences(a, b):
    fa = {p: v for p, v in flatten(a) if p not in IGNORED}
    fb = {p: v for p, v in flatten(b) if p not in IGNORED}
    return sorted("/".join(p) for p in set(fa) | set(fb) if fa.get(p) != fb.get(p))


def main():
    if len(sys.argv) < 3:
        raise SystemExit("usage: compare_binaries.py OLD NEW [INSTANCE ...]")
    old, new, *instances = sys.argv[1:]
    if not instances:
        instances = [f"platforms/data/carrier/C{c}-P{p}.json" for c in range(1, 5) for p in range(1, 5)]
    settings = [
        ["--improve", "0"],
        ["--improve", "0", "--central"],
        ["--improve", "0", "--strategy", "marginal-cost", "--backtracking", "chronological"],
        ["--improve", "0", "--strategy", "marginal-cost", "--backtracking", "search-up-down", "--order", "bids"],
        ["--improve", "0", "--strategy", "marginal-cost", "--search", "delegator"],
    ]
    tightest = {}
    try:
        import csv
        for r in csv.DictReader(open("docs/study/tightest.csv")):
            if r["status"] == "ok" and r["tightest_proven"] == "true":
                tightest[r["instance"]] = int(r["expected_execution_time"])
    except OSError:
        pass
    failed = 0
    runs = 0
    for inst in instances:
        name = inst.rsplit("/", 1)[-1].removesuffix(".json")
        bounded = []
        if name in tightest:
            # Bounded searches backtrack: 5% above the proven tightest, every mode.
            bound = str(-(-tightest[name] * 105 // 100))
            for mode in ["chronological", "backjumping", "search-up-down"]:
                bounded.append(["--bound", bound, "--strategy", "marginal-cost", "--order", "bids", "--backtracking", mode])
        for s in settings + bounded:
            args = ["--instance", inst, *s]
            a, b = run(old, args), run(new, args)
            runs += 1
            diff = differences(a, b)
            if diff:
                failed += 1
                print(f"DIFFERENT {name} {' '.join(s)}: {', '.join(diff[:12])}")
            else:
                m = a.get("messages", {})
                print(f"same {name} {' '.join(s)}: makespan {a.get('expected_execution_time')}, messages {m}")
    print(f"{runs - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
