"""pchekov: chance-constrained motion planning (p-Chekov) for robot arms in MuJoCo.

The C++ library in Python; docs/python.md is the reference. A plan of the demo's query,
executed 100 times::

    import pchekov
    robot = pchekov.load_scene("pole")
    planner = pchekov.Planner(robot)          # the roadmap, cached as `pchekov plan` caches it
    plan = planner.plan(start, goal, chance=0.1)
    batch = pchekov.execute(robot, plan, runs=100, seed=1)
    print(plan.total_risk, batch.continuous)

Errors of the library raise pchekov.Error (a ValueError) with its one-line message; long calls
release the GIL and stop on Ctrl-C (KeyboardInterrupt).
"""
from ._pchekov import (
    CollisionChecker,
    CollisionRate,
    EdgeCheck,
    Error,
    Execution,
    NoiseModel,
    Plan,
    Planner,
    Robot,
    Stopped,
    Trajectory,
    TrajectoryRisk,
    ValidationReport,
    clopper_pearson,
    data_dir,
    default_cache_dir,
    execute,
    find_scene,
    load_scene,
    lqg_mp,
    read_execution,
    read_plan,
    render,
    sample_queries,
    set_log_level,
    trajectory_risk,
    validate,
)
from ._pchekov import __version__
from .summary import planning_seconds, summary_table

__all__ = [name for name in dir() if not name.startswith("_")]
