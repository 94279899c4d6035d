#!/usr/bin/env python3
"""What Python adds to a plan call: p-Chekov on the demo's query (roadmap loaded once).

    PYTHONPATH=build/python /usr/bin/python3 python/bench_overhead.py [--repeats 20]

Times Planner.plan from Python, and within each call the library's planning call alone
(plan.seconds: PChekov::Plan on the worker thread); their difference is what the binding adds
(argument conversion, the worker thread, the plan file object, the wake-up). For reference it
also times the same PChekov::Plan call made in C++ inside the extension without Python,
alternating with the Python calls. Prints the medians and ratios (docs/python.md).
"""
import argparse
import os
import pathlib
import statistics
import sys
import time

root = pathlib.Path(__file__).resolve().parents[1]
try:
    import pchekov
except ImportError:
    sys.path.insert(0, str(root / "build" / "python"))
    import pchekov

START = [0.8027, -0.0634, 0.7065, 0.7107, -0.9147, 1.5849, 1.7521]
GOAL = [0.0057, -0.4797, 0.6632, 2.0089, -1.6010, 0.8813, 1.1445]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--roadmap-nodes", type=int, default=1000)
    args = parser.parse_args()
    os.environ.setdefault("PCHEKOV_CACHE_DIR", str(root / "cache"))
    robot = pchekov.load_scene("pole")
    planner = pchekov.Planner(robot, roadmap_nodes=args.roadmap_nodes)
    planner.plan(START, GOAL)  # warm up
    wall, inside, cpp = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        plan = planner.plan(START, GOAL)
        wall.append(time.perf_counter() - t0)
        inside.append(plan.seconds)
        assert plan.succeeded, plan.message
        cpp += planner._bench_plan_cpp(START, GOAL, 1)
    added = [w - s for w, s in zip(wall, inside)]
    m = statistics.median
    print("p-Chekov plan of the demo's query, %d milestones, %d calls each:"
          % (planner.roadmap_size, args.repeats))
    print("  Planner.plan from Python       median %.4f s" % m(wall))
    print("    of which PChekov::Plan       median %.4f s" % m(inside))
    print("    added by Python              median %.2f ms (max %.2f ms): %.2f%% of the call"
          % (1e3 * m(added), 1e3 * max(added), 100 * m(added) / m(inside)))
    print("  PChekov::Plan from C++ alone   median %.4f s: Python / C++ = %.3f"
          % (m(cpp), m(wall) / m(cpp)))


if __name__ == "__main__":
    main()
