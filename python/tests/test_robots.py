"""A second robot works from Python as from the CLI: the iiwa at its shelf."""
import numpy as np

import pchekov
from conftest import CACHE, NODES, cli, without_times, load_json


def test_iiwa_plans_as_the_cli_plans(tmp):
    robot = pchekov.load_scene("iiwa_shelf")
    assert robot.dof == 7 and robot.scene_path.endswith("scenes/iiwa_shelf.xml")
    checker = pchekov.CollisionChecker(robot)
    start, goal = pchekov.sample_queries(checker, 1, 5)[0]
    planner = pchekov.Planner(checker, roadmap_nodes=NODES, cache_dir=CACHE)
    plan = planner.plan(start, goal, deterministic=True, time_limit=None)
    path = tmp / "cli_iiwa.json"
    text = lambda v: ",".join(repr(float(x)) for x in v)
    cli("plan", "--scene", "iiwa_shelf", "--start", text(start), "--goal", text(goal),
        "--roadmap-nodes", NODES, "--cache-dir", CACHE, "--no-time-limit", "--deterministic",
        "--out", path)
    expected = pchekov.read_plan(str(path))
    assert plan.status == expected.status
    np.testing.assert_array_equal(plan.trajectory.q, expected.trajectory.q)
    np.testing.assert_array_equal(plan.waypoint_risk, expected.waypoint_risk)
    mine = tmp / "py_iiwa.json"
    plan.save(str(mine))
    assert without_times(load_json(mine)) == without_times(load_json(path))
