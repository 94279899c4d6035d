#!/usr/bin/env python3
"""Compares two `pchekov experiment` results folders on the cases both hold.

Usage: tools/compare_runs.py RUN_A RUN_B [--cases N] [--same-records [--ignore FIELD ...]]

Reads each folder's cases.jsonl and prints, for the first N cases (default: all that both
folders hold), the figures of summary.md's table recomputed over those cases only, then how
many cases' continuous-time satisfaction differs (satisfied only in RUN_A, only in RUN_B) and
each of them. With --same-records it also checks that every case's record is the same in both
folders in every field but the wall-clock times (seconds, *_seconds) and the fields named by
--ignore (at any depth: `--ignore motion_risk` compares a run that reports whole-motion risks
with one that does not), and lists the fields that differ.
Exit status 1 with a one-line message when a folder has no cases.jsonl, the two hold different
starts and goals, or (with --same-records) a record differs.
"""
import argparse
import json
import os
import statistics
import sys


def load(folder, cases):
    path = os.path.join(folder, "cases.jsonl")
    try:
        with open(path) as f:
            records = [json.loads(line) for line in f if line.strip()]
    except (OSError, ValueError) as e:
        sys.exit(f"compare_runs: cannot read {path}: {e}")
    return {r["case"]: r for r in records if cases is None or r["case"] < cases}


def figures(records):
    done = [r for r in records if r["status"] == "done"]
    if not done:
        return None
    p = [r["pchekov"] for r in done]
    c = [r["chekov"] for r in done]
    satisfied = [x for x in p if x.get("satisfies_continuous")]
    both = [r for r in done if r["pchekov"].get("executed") and r["chekov"].get("executed")]
    executed = [x["continuous"]["rate"] for x in p if x.get("executed")]
    return [
        ("cases evaluated (filtered)",
         f"{len(done)} ({sum(r['status'] == 'filtered' for r in records)})"),
        ("planning time, Chekov / p-Chekov (median, s)",
         f"{statistics.median(x['planning_seconds'] for x in c):.3f} / "
         f"{statistics.median(x['planning_seconds'] for x in p):.3f}"),
        ("p-Chekov's risk estimation (median, s)",
         f"{statistics.median(x['risk_seconds'] for x in p):.3f}"),
        ("p-Chekov iterations (mean)", f"{statistics.mean(x['iterations'] for x in p):.2f}"),
        ("overall collision rate, p-Chekov",
         f"{100 * statistics.mean(executed):.2f}%" if executed else "n/a"),
        ("continuous-time chance constraint satisfied",
         f"{len(satisfied)} ({100 * len(satisfied) / len(done):.2f}%)"),
        ("satisfied cases: mean collision rate",
         f"{100 * statistics.mean(x['continuous']['rate'] for x in satisfied):.2f}%"
         if satisfied else "n/a"),
        ("path length, p-Chekov / Chekov",
         f"{sum(r['pchekov']['path_length'] for r in both) / sum(r['chekov']['path_length'] for r in both):.2f}"
         if both else "n/a"),
    ]


def without_times(value, ignored=()):
    """The record with every wall-clock field (seconds, *_seconds) and every field named in
    `ignored` left out, at any depth."""
    if isinstance(value, dict):
        return {k: without_times(v, ignored) for k, v in value.items()
                if k != "seconds" and not k.endswith("_seconds") and k not in ignored}
    return value


def differing_fields(x, y, prefix=""):
    """Dotted names of the fields whose values differ between two records."""
    if isinstance(x, dict) and isinstance(y, dict):
        names = []
        for k in sorted(set(x) | set(y)):
            names += differing_fields(x.get(k), y.get(k), f"{prefix}{k}.")
        return names
    return [] if x == y else [prefix.rstrip(".")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     epilog=__doc__.split("\n\n")[2])
    parser.add_argument("run_a")
    parser.add_argument("run_b")
    parser.add_argument("--cases", type=int, help="only the first N cases")
    parser.add_argument("--same-records", action="store_true",
                        help="require equal records but for their seconds and *_seconds fields")
    parser.add_argument("--ignore", action="append", default=[], metavar="FIELD",
                        help="with --same-records, leave this field out too (repeatable)")
    args = parser.parse_args()
    if args.ignore and not args.same_records:
        sys.exit("compare_runs: --ignore needs --same-records")
    a, b = load(args.run_a, args.cases), load(args.run_b, args.cases)
    common = sorted(set(a) & set(b))
    if not common:
        sys.exit("compare_runs: the two folders hold no case in common")
    for k in common:
        if a[k]["start"] != b[k]["start"] or a[k]["goal"] != b[k]["goal"]:
            sys.exit(f"compare_runs: case {k} has another start or goal in {args.run_b}")
    fa = figures([a[k] for k in common])
    fb = figures([b[k] for k in common])
    if fa is None or fb is None:
        sys.exit("compare_runs: no evaluated case in common")
    print(f"{len(common)} cases in common (0 to {common[-1]})")
    width = max(len(name) for name, _ in fa)
    print(f"{'':{width}}  {args.run_a:>24}  {args.run_b:>24}")
    for (name, va), (_, vb) in zip(fa, fb):
        print(f"{name:{width}}  {va:>24}  {vb:>24}")
    differ = []
    for k in common:
        if a[k]["status"] != "done" or b[k]["status"] != "done":
            continue
        x, y = a[k]["pchekov"], b[k]["pchekov"]
        if bool(x.get("satisfies_continuous")) != bool(y.get("satisfies_continuous")):
            differ.append(k)
    only_a = sum(1 for k in differ if a[k]["pchekov"].get("satisfies_continuous"))
    print(f"cases whose continuous-time satisfaction differs: {len(differ)} (satisfied only in "
          f"{args.run_a}: {only_a}, only in {args.run_b}: {len(differ) - only_a})")
    for k in differ:
        x, y = a[k]["pchekov"], b[k]["pchekov"]
        print(f"  case {k}: {x['pchekov_status']}, rate {x['continuous']['rate']:.2f} "
              f"(estimate {x['estimated_risk']:.3f}) against {y['pchekov_status']}, rate "
              f"{y['continuous']['rate']:.2f} (estimate {y['estimated_risk']:.3f})")
    if args.same_records:
        ignored = set(args.ignore)
        changed = {k: differing_fields(without_times(a[k], ignored), without_times(b[k], ignored))
                   for k in common}
        changed = {k: v for k, v in changed.items() if v}
        but = "their times" + "".join(f", {name}" for name in args.ignore)
        print(f"records equal but for {but}: {len(common) - len(changed)} of {len(common)}")
        for k, fields in changed.items():
            print(f"  case {k} differs in {', '.join(fields)}")
        if changed:
            sys.exit(1)


if __name__ == "__main__":
    main()
