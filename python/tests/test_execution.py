"""Executions, their files and rates, validation, and how long calls release the GIL and stop on
Ctrl-C."""
import threading
import time

import numpy as np
import pytest

import pchekov
from conftest import cli, cli_error, interrupted, load_json, without_times

RUNS = 6


@pytest.fixture(scope="session")
def executions(robot, pchekov_plans, tmp):
    """The CLI's plan file executed by Python and by the CLI, RUNS runs with seed 1."""
    _, cli_plan = pchekov_plans
    path = tmp / "cli_exec.json"
    cli("execute", "--plan", cli_plan, "--runs", RUNS, "--seed", 1, "--out", path)
    mine = pchekov.execute(robot, pchekov.read_plan(str(cli_plan)), runs=RUNS, seed=1, threads=2)
    return mine, path


def test_execution_equals_the_clis(executions, tmp):
    mine, cli_path = executions
    expected = pchekov.read_execution(str(cli_path))
    assert len(mine) == RUNS and mine.gains == "plan" and mine.planner == "p-chekov"
    for name in ("collided", "collided_discrete", "first_collision_time", "first_collision_waypoint",
                 "max_position_error", "max_end_effector_error", "saturated_steps", "end_time"):
        np.testing.assert_array_equal(getattr(mine, name), getattr(expected, name), err_msg=name)
    for rate in ("continuous", "discrete"):
        a, b = getattr(mine, rate), getattr(expected, rate)
        assert (a.collisions, a.runs, a.rate, a.lower, a.upper) == \
               (b.collisions, b.runs, b.rate, b.lower, b.upper)
    np.testing.assert_array_equal(mine.run(3)["end_effector_trace"],
                                  expected.run(3)["end_effector_trace"])
    saved = tmp / "py_exec.json"
    mine.save(str(saved))
    assert mine.path == str(saved)
    assert without_times(load_json(saved)) == without_times(load_json(cli_path))
    assert pchekov.read_execution(str(saved)).to_json() == saved.read_text()


def test_execution_arrays_and_rates(executions, plan):
    mine, _ = executions
    assert mine.collided.dtype == np.bool_ and mine.collided.shape == (RUNS,)
    assert mine.first_collision_time.dtype == np.float64
    assert mine.first_collision_waypoint.dtype.kind == "i"
    assert mine.continuous.collisions == mine.collided.sum()
    assert mine.discrete.collisions == mine.collided_discrete.sum()
    # a run that collides at a waypoint collides in continuous time too
    assert np.all(mine.collided | ~mine.collided_discrete)
    assert np.all((mine.first_collision_time >= 0) == mine.collided)
    ci = pchekov.clopper_pearson(mine.continuous.collisions, RUNS)
    assert (ci.lower, ci.upper) == (mine.continuous.lower, mine.continuous.upper)
    assert mine.satisfies_continuous == (mine.continuous.collisions <= 1.5 * 0.1 * RUNS)
    assert mine.chance == plan.chance
    run = mine.run(0)
    T = len(plan.trajectory)
    assert run["waypoint_deviation"].shape == (T, 14) and run["end_effector_trace"].shape[1] == 3
    np.testing.assert_allclose(run["end_time"], plan.trajectory.duration)
    with pytest.raises(IndexError):
        mine.run(RUNS)


def test_execute_errors(robot, pchekov_plans, tmp):
    plan, cli_plan = pchekov_plans
    with pytest.raises(pchekov.Error, match="^runs: must be >= 1, got 0$"):
        pchekov.execute(robot, plan, runs=0)
    with pytest.raises(pchekov.Error, match=r"^chance: must be in \(0, 1\)"):
        pchekov.execute(robot, plan, chance=1.0)
    # a plan of another scene: the CLI's message
    container = pchekov.load_scene("container")
    with pytest.raises(pchekov.Error) as e:
        pchekov.execute(container, pchekov.read_plan(str(cli_plan)), runs=1)
    assert str(e.value) == cli_error("execute", "--plan", cli_plan, "--scene", "container",
                                     "--runs", 1, "--out", tmp / "never.json")
    with pytest.raises(pchekov.Error) as e:
        pchekov.read_execution(str(cli_plan))
    assert str(e.value).startswith(str(cli_plan) + ": ")


def test_execute_releases_the_gil(robot, plan):
    """Python runs beside an execution in another thread, and the robot's noise model cannot
    change under it."""
    done = []
    worker = threading.Thread(target=lambda: done.append(pchekov.execute(robot, plan, runs=8,
                                                                         threads=1)))
    worker.start()
    ticks, refused = 0, 0
    while worker.is_alive():
        ticks += 1
        if refused == 0:
            try:
                robot.noise = robot.noise
            except pchekov.Error as e:
                assert "while a call on this robot runs" in str(e)
                refused += 1
        time.sleep(0.001)
    worker.join()
    assert len(done[0]) == 8
    assert ticks > 20 and refused == 1
    robot.noise = robot.noise  # free again


def test_ctrl_c_stops_an_execution(robot, plan):
    assert interrupted(lambda: pchekov.execute(robot, plan, runs=100000, threads=2)) < 2.0
    # the robot is free and the module still works
    robot.noise = robot.noise
    assert len(pchekov.execute(robot, plan, runs=1)) == 1


def test_ctrl_c_stops_a_risk_estimate(checker, plan):
    # 200000 samples per waypoint, each checked: a minute's work
    huge = lambda: pchekov.trajectory_risk(checker, plan, plan.covariances, samples=200_000,
                                          shortcut=False, threads=2)
    assert interrupted(huge) < 2.0


def test_validate_equals_the_clis(robot, pchekov_plans, tmp):
    _, cli_plan = pchekov_plans
    path = tmp / "cli_validation.json"
    cli("validate", "--plan", cli_plan, "--runs", 30, "--seed", 2, "--json", path)
    report = pchekov.validate(robot, pchekov.read_plan(str(cli_plan)), runs=30, seed=2, threads=2)
    assert report.runs == 30 and report.waypoints == 20
    assert report.ok == (report.disagreements == [])
    assert all(isinstance(d, str) for d in report.disagreements)
    assert without_times(report.as_dict()) == without_times(load_json(path))
    assert report.to_text().count("\n") > 20
    with pytest.raises(pchekov.Error, match="runs"):
        pchekov.validate(robot, pchekov.read_plan(str(cli_plan)), runs=10)
    with pytest.raises(TypeError, match="unknown keyword 'tolerance'"):
        pchekov.validate(robot, pchekov.read_plan(str(cli_plan)), runs=30, tolerance=1)


def test_summary_table_is_the_clis(executions, pchekov_plans):
    _, cli_plan = pchekov_plans
    _, cli_exec = executions
    expected = cli("summary", "--plan", cli_plan, "--exec", cli_exec).stdout
    pair = (pchekov.read_plan(str(cli_plan)), pchekov.read_execution(str(cli_exec)))
    assert pchekov.summary_table([pair]) + "\n" == expected
    assert pchekov.planning_seconds(pair[0]) == pytest.approx(
        sum(it["planning_seconds"] + it["risk_seconds"] for it in pair[0].iterations))
