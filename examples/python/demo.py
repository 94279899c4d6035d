#!/usr/bin/env python3
"""tools/demo.sh in Python: the demo's query on the pole scene planned with deterministic Chekov
and with p-Chekov (chance constraint 0.1), each executed 100 times in full MuJoCo dynamics, and
`pchekov summary`'s side-by-side table. The same settings and seeds as the demo, so the same
estimated risks and collision rates.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/demo.py [--out DIR]

Run from the repository, it finds build/python itself and shares the demo's roadmap cache
(cache/, unless PCHEKOV_CACHE_DIR is set). --out DIR also saves the plans and executions there,
as the demo saves them in renders/.
"""
import argparse
import os
import pathlib
import sys

root = pathlib.Path(__file__).resolve().parents[2]
try:
    import pchekov
except ImportError:  # run from the repository: the build tree's package
    sys.path.insert(0, str(root / "build" / "python"))
    import pchekov

START = [0.8027, -0.0634, 0.7065, 0.7107, -0.9147, 1.5849, 1.7521]
GOAL = [0.0057, -0.4797, 0.6632, 2.0089, -1.6010, 0.8813, 1.1445]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="folder for the plans and executions (JSON)")
    args = parser.parse_args()
    if (root / "tools" / "demo.sh").exists():  # in-tree runs share the demo's cache
        os.environ.setdefault("PCHEKOV_CACHE_DIR", str(root / "cache"))

    robot = pchekov.load_scene("pole")
    planner = pchekov.Planner(robot)  # 1000 milestones, as `pchekov plan`
    rows = []
    for name, deterministic in (("chekov", True), ("pchekov", False)):
        plan = planner.plan(START, GOAL, deterministic=deterministic, chance=0.1)
        print("%s: %s, estimated risk %.4f" % (plan.planner, plan.pchekov_status, plan.total_risk))
        batch = pchekov.execute(robot, plan, runs=100, seed=1)
        if args.out:
            os.makedirs(args.out, exist_ok=True)
            plan.save(os.path.join(args.out, "demo_%s.json" % name))
            batch.save(os.path.join(args.out, "demo_%s_exec.json" % name))
        rows.append((plan, batch))
    print()
    print(pchekov.summary_table(rows))


if __name__ == "__main__":
    main()
