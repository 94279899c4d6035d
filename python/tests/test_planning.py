"""Planning, plans and their files, LQG-MP and risk estimates: shapes, analytic facts, and the
same results as the CLI for the same inputs."""
import numpy as np
import pytest

import pchekov
from conftest import (CACHE, GOAL, GOAL_TEXT, NODES, START, START_TEXT, cli, cli_error,
                      load_json, without_times)


def test_planner_uses_the_cached_roadmap(planner, checker):
    assert planner.roadmap_size == NODES and planner.roadmap_edges > NODES
    assert planner.cache_path.startswith(CACHE + "/roadmap-")
    assert planner.checker is checker
    with pytest.raises(TypeError, match="expected a pchekov.Robot or pchekov.CollisionChecker"):
        pchekov.Planner("pole")


def test_default_cache_dir_is_the_clis(monkeypatch):
    monkeypatch.setenv("PCHEKOV_CACHE_DIR", "/tmp/a")
    assert pchekov.default_cache_dir() == "/tmp/a"
    monkeypatch.delenv("PCHEKOV_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/tmp/x")
    assert pchekov.default_cache_dir() == "/tmp/x/pchekov"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", "/tmp/h")
    assert pchekov.default_cache_dir() == "/tmp/h/.cache/pchekov"


def test_plan_shapes_and_facts(plan):
    assert plan.planner == "p-chekov" and plan.succeeded and plan.status == "success"
    t = plan.trajectory
    T = len(t)
    assert T == 20  # TrajOpt's default waypoints
    for a in (t.q, t.qd, t.qdd):
        assert a.shape == (T, 7) and a.dtype == np.float64
    np.testing.assert_array_equal(t.q[0], START)
    np.testing.assert_array_equal(t.q[-1], GOAL)
    np.testing.assert_array_equal(t.qd[0], np.zeros(7))  # at rest at both ends
    np.testing.assert_array_equal(t.qd[-1], np.zeros(7))
    assert t.duration == pytest.approx(t.dt * (T - 1))
    cov = plan.covariances
    assert cov.shape == (T, 7, 7)
    np.testing.assert_allclose(cov, cov.transpose(0, 2, 1), atol=1e-15)
    assert np.all(np.linalg.eigvalsh(cov) > -1e-12)
    assert plan.waypoint_risk.shape == (T,) and plan.segment_risk.shape == (T - 1,)
    assert plan.segment_bound.shape == (T - 1,)
    assert plan.risk_settings["mode"] == "continuous"
    assert plan.total_risk == pytest.approx(plan.segment_risk.sum(), abs=1e-12)
    # a segment's risk includes both its ends'
    assert np.all(plan.segment_risk >= np.maximum(plan.waypoint_risk[:-1], plan.waypoint_risk[1:]))
    assert plan.lqr_gains.shape == (T - 1, 7, 14) and plan.kalman_gains.shape[:2] == (T, 14)
    assert plan.clearance.shape == (T,) and np.all(plan.clearance > 0)
    assert plan.chance == 0.1 and plan.chance_constraint_met == (plan.total_risk <= 0.1)
    assert len(plan.iterations) >= 1 and plan.iterations[-1]["hit_in"].shape == (T,)
    assert plan.seconds > 0


@pytest.mark.parametrize("which", ["pchekov_plans", "chekov_plans"])
def test_plans_equal_the_clis(which, request, tmp):
    plan, cli_path = request.getfixturevalue(which)
    expected = pchekov.read_plan(str(cli_path))
    assert expected.path == str(cli_path)
    for a, b in ((plan.trajectory.q, expected.trajectory.q),
                 (plan.trajectory.qd, expected.trajectory.qd),
                 (plan.trajectory.qdd, expected.trajectory.qdd),
                 (plan.segment_risk, expected.segment_risk),
                 (plan.waypoint_risk, expected.waypoint_risk),
                 (plan.covariances, expected.covariances),
                 (plan.lqr_gains, expected.lqr_gains)):
        np.testing.assert_array_equal(a, b)
    assert plan.total_risk == expected.total_risk
    assert plan.pchekov_status == expected.pchekov_status
    # the file Python saves is the CLI's, but for times
    mine = tmp / ("py_" + cli_path.name)
    plan.save(str(mine))
    assert plan.path == str(mine)
    assert without_times(load_json(mine)) == without_times(load_json(cli_path))


def test_refined_trajectory_measure_plan_is_the_clis(planner, tmp):
    path = tmp / "refined.json"
    options = ("--risk-measure", "trajectory", "--refinements", "1")
    cli("plan", "--scene", "pole", "--start", START_TEXT, "--goal", GOAL_TEXT,
        "--roadmap-nodes", NODES, "--cache-dir", CACHE, "--no-time-limit", "--out", path,
        *options)
    plan = planner.plan(START, GOAL, risk_measure="trajectory", refinements=1, time_limit=None)
    expected = pchekov.read_plan(str(path))
    np.testing.assert_array_equal(plan.trajectory.q, expected.trajectory.q)
    assert plan.trajectory_risk == expected.trajectory_risk
    assert len(plan.iterations) == len(expected.iterations) >= 2  # the first met, then one more
    assert plan.trajectory_risk["interval"][1] <= plan.chance
    with pytest.raises(pchekov.Error) as e:
        planner.plan(START, GOAL, risk_measure="sum")
    assert "unknown risk measure 'sum' (union or trajectory)" in str(e.value)
    with pytest.raises(pchekov.Error) as e:
        planner.plan(START, GOAL, refinements=-1)
    assert str(e.value) == "PChekov: refinements must be >= 0, got -1"
    with pytest.raises(pchekov.Error) as e:
        planner.plan(START, GOAL, patience=-1)
    assert str(e.value) == "PChekov: patience must be >= 0, got -1"


def test_deterministic_plan_is_riskier(pchekov_plans, chekov_plans):
    plan, chekov = pchekov_plans[0], chekov_plans[0]
    assert chekov.planner == "chekov" and len(chekov.iterations) == 1
    assert plan.total_risk < chekov.total_risk


def test_read_plan_round_trips(pchekov_plans):
    _, cli_path = pchekov_plans
    text = cli_path.read_text()
    assert pchekov.read_plan(str(cli_path)).to_json() == text
    assert pchekov.read_plan(str(cli_path)).as_dict()["planner"] == "p-chekov"


def test_read_plan_errors_are_the_clis(tmp):
    missing = str(tmp / "missing.json")
    with pytest.raises(pchekov.Error) as e:
        pchekov.read_plan(missing)
    assert str(e.value) == cli_error("execute", "--plan", missing)
    bad = tmp / "bad.json"
    bad.write_text("{\"version\": 2}")
    with pytest.raises(pchekov.Error) as e:
        pchekov.read_plan(str(bad))
    assert str(e.value) == cli_error("execute", "--plan", bad)


def test_plan_errors_are_the_clis(planner, robot):
    far = GOAL.copy()
    far[0] = robot.upper_limits[0] + 1
    far_text = ",".join(repr(x) for x in far)
    with pytest.raises(pchekov.Error) as e:
        planner.plan(START, far)
    expected = cli_error("plan", "--start", START_TEXT, "--goal", far_text, "--roadmap-nodes", NODES,
                         "--cache-dir", CACHE)
    assert "--" + str(e.value) == expected  # the CLI names --goal
    with pytest.raises(pchekov.Error) as e:
        planner.plan(START, GOAL, chance=1.5)
    assert str(e.value) == cli_error("plan", "--start", START_TEXT, "--goal", GOAL_TEXT,
                                     "--chance", 1.5, "--roadmap-nodes", NODES, "--cache-dir", CACHE)
    assert str(e.value) == "PChekov: chance must be in (0, 1), got 1.5"
    with pytest.raises(ValueError, match=r"^goal: expected a float64 array of shape \(7,\), got shape \(6,\)$"):
        planner.plan(START, GOAL[:6])
    with pytest.raises(pchekov.Error, match="unknown estimator 'magic'"):
        planner.plan(START, GOAL, estimator="magic")
    with pytest.raises(pchekov.Error, match=r"^threads: must be >= 0"):
        planner.plan(START, GOAL, threads=-1)
    with pytest.raises(pchekov.Error, match=r"^waypoints: must be in \[3, 1000\], got 2$"):
        planner.plan(START, GOAL, waypoints=2)
    with pytest.raises(TypeError):
        planner.plan(START, GOAL, 0.1)  # settings are keywords


def test_lqg_mp_gives_the_plans_covariances(robot, plan):
    cov = pchekov.lqg_mp(robot, plan)
    assert cov.shape == (len(plan.trajectory), 7, 7) and cov.dtype == np.float64
    np.testing.assert_array_equal(cov, plan.covariances)
    # twice the noise std, four times the covariance (LQG-MP is linear in the noise covariances)
    np.testing.assert_allclose(pchekov.lqg_mp(robot, plan.trajectory, noise=robot.noise.scaled(2)),
                               4 * cov, rtol=1e-9, atol=1e-15)
    with pytest.raises(TypeError, match="^lqg_mp: trajectory: expected a pchekov.Trajectory"):
        pchekov.lqg_mp(robot, np.zeros((20, 7)))


def test_trajectory_risk_gives_the_plans_risks(checker, plan):
    risk = pchekov.trajectory_risk(checker, plan, plan.covariances, threads=2)
    np.testing.assert_array_equal(risk.segment, plan.segment_risk)
    np.testing.assert_array_equal(risk.waypoint, plan.waypoint_risk)
    assert risk.total == plan.total_risk and risk.collision_checks > 0
    # discrete mode: the sum of the waypoint risks, no segments; independent of the threads
    discrete = pchekov.trajectory_risk(checker, plan.trajectory, plan.covariances, mode="discrete",
                                       threads=1)
    np.testing.assert_array_equal(discrete.waypoint, plan.waypoint_risk)
    assert discrete.segment.shape == (0,)
    assert discrete.total == pytest.approx(plan.waypoint_risk.sum(), abs=1e-15)
    # zero covariance: the nominal trajectory, which is free
    zero = pchekov.trajectory_risk(checker, plan, np.zeros_like(plan.covariances), mode="discrete")
    np.testing.assert_array_equal(zero.waypoint, np.zeros(len(plan.trajectory)))
    with pytest.raises(ValueError, match=r"^covariances: expected a float64 array of shape \(20, 7, 7\), got shape \(20, 7\)$"):
        pchekov.trajectory_risk(checker, plan, plan.covariances[:, 0])


def test_trajectory_from_path():
    t = pchekov.Trajectory.from_path(np.array([START, GOAL]), 0.5)
    assert len(t) == 2 and t.dt == 0.5
    np.testing.assert_array_equal(t.q, [START, GOAL])
    np.testing.assert_array_equal(t.qd, np.zeros((2, 7)))
    same = pchekov.Trajectory(t.q, t.qd, t.qdd, t.dt)
    np.testing.assert_array_equal(same.qdd, t.qdd)
    with pytest.raises(ValueError, match=r"^qd: expected a float64 array of shape \(T, 7\)"):
        pchekov.Trajectory(t.q, t.qd[:, :3], t.qdd, t.dt)
    with pytest.raises(pchekov.Error, match="dt"):
        pchekov.Trajectory(t.q, t.qd, t.qdd, 0.0)


def test_a_failed_plan_is_returned_not_raised(planner, robot):
    plan = planner.plan(START, GOAL, time_limit=1e-9)  # the deadline comes before any seed
    assert not plan.succeeded and plan.status == "time limit"
    assert plan.pchekov_status == "planning failure" and "time limit" in plan.message
    assert len(plan.trajectory) == 0 and plan.covariances.shape == (0, 7, 7)
    with pytest.raises(pchekov.Error, match=r"^plan: the plan has no trajectory to execute \(status 'time limit'"):
        pchekov.execute(robot, plan)
