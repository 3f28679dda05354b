#!/usr/bin/env python3
"""Writes the forged mission reports of tests/data/hostile/reports/ (issue 24) from genuine
ones: `python3 scripts/forge_reports.py VICTIM.json ASSIGNED.json C2P3.json`, where VICTIM is
`rade execute platforms/data/scenarios/victim_search_6_2.json --json`, ASSIGNED the same of
tests/data/scenarios/victim_assigned.json and C2P3 `rade execute --instance
platforms/data/carrier/C2-P3.json --json`. Each forgery is one the checker must refuse."""

import copy
import json
import sys

OUT = "tests/data/hostile/reports/"


def write(name, report):
    with open(OUT + name, "w") as f:
        json.dump(report, f, indent=1, sort_keys=True)
        f.write("\n")


def forge(base, change):
    r = copy.deepcopy(base)
    change(r)
    return r


def shift(r, by):
    for e in r["executed"]:
        e["actual_start"] += by
        e["actual_end"] += by
    r["actual_makespan"] += by


def node(r, name):
    return next(e for e in r["executed"] if e["node"] == name)


victim, assigned, carrier = (json.load(open(f)) for f in sys.argv[1:4])
write("victim-missing-node.json",
      forge(victim, lambda r: r["executed"].remove(node(r, "tau4"))))
write("victim-no-records.json", forge(victim, lambda r: r.update(executed=[])))
write("victim-status-Done.json",
      forge(victim, lambda r: node(r, "tau4").update(status="Done")))
write("victim-status-skipped.json",
      forge(victim, lambda r: node(r, "tau4").update(status="skipped")))
write("victim-wrapping.json", forge(victim, lambda r: node(r, "tau4").update(
    actual_start=2**63 - 1, actual_end=-(2**63) + 211)))
write("victim-negative.json", forge(victim, lambda r: shift(r, -10_000)))
write("victim-past-bound.json", forge(victim, lambda r: shift(r, 1_000)))
write("victim-makespan.json", forge(victim, lambda r: r.update(actual_makespan=100)))
write("victim-repair-index.json", forge(victim, lambda r: node(r, "tau4").update(repair=1)))
# Times that keep every other rule (P1 flies home from Section2 in 270; P2 scans Section2
# after Section1 in 1150 and flies home from there in 216): only the platform rule breaks.
def tau4_on_p1(r):
    node(r, "tau4").update(platform="P1", actual_start=1063, actual_end=1333)
    r["actual_makespan"] = 1333


write("assigned-tau4-on-P1.json", forge(assigned, tau4_on_p1))


def one_scanner(r):
    node(r, "tau3").update(platform="P2", actual_start=1030, actual_end=2180)
    node(r, "tau4").update(platform="P2", actual_start=2180, actual_end=2396)
    r["actual_makespan"] = 2396


write("assigned-one-scanner.json", forge(assigned, one_scanner))
write("C2-P3-missing-job.json", forge(carrier, lambda r: r["executed"].pop()))
write("C2-P3-empty.json", forge(carrier, lambda r: r.update(executed=[])))
write("C2-P3-wrapping.json", forge(carrier, lambda r: r["executed"][-1].update(
    actual_start=2**63 - 1, actual_end=-(2**63) + 211)))
