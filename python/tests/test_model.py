"""Scenes, robots, noise models, collision and distance queries, sampled queries."""
import json

import numpy as np
import pytest

import pchekov
from conftest import START, GOAL, cli, cli_error


def test_robot_properties(robot):
    assert robot.dof == 7
    assert robot.scene_path.endswith("/scenes/tabletop_pole.xml")
    assert robot.arm in robot.arms
    assert len(robot.joint_names) == 7 and len(set(robot.joint_names)) == 7
    for limits in (robot.lower_limits, robot.upper_limits, robot.velocity_limits, robot.home):
        assert limits.shape == (7,) and limits.dtype == np.float64
    assert np.all(robot.lower_limits < robot.upper_limits)
    assert np.all((robot.lower_limits <= robot.home) & (robot.home <= robot.upper_limits))
    assert np.all(robot.velocity_limits > 0)
    assert len(robot.model_hash) == 16
    # the CLI checks the same scene file
    assert robot.scene_path in cli("check", "--scene", "pole").stdout


def test_outputs_are_read_only_copies(robot):
    home = robot.home
    with pytest.raises(ValueError):
        home[0] = 1.0
    assert robot.home is not home


def test_unknown_scene_gives_the_clis_message():
    with pytest.raises(pchekov.Error) as e:
        pchekov.load_scene("nope")
    assert isinstance(e.value, ValueError)
    # the CLI names its option --scene, Python the argument scene
    assert "--" + str(e.value) == cli_error("check", "--scene", "nope")
    assert str(e.value).startswith("scene: ")


def test_unknown_arm(robot):
    with pytest.raises(pchekov.Error, match="arm"):
        pchekov.load_scene("pole", arm="tentacle")


def test_noise_model(robot):
    noise = robot.noise
    assert noise.dof == 7
    assert noise.initial_position_std.shape == (7,)
    assert noise.as_dict()["encoder_std"] == noise.encoder_std
    scaled = noise.scaled(2.0)
    np.testing.assert_array_equal(scaled.initial_position_std, 2 * noise.initial_position_std)
    np.testing.assert_array_equal(scaled.acceleration_psd, 4 * noise.acceleration_psd)
    other = pchekov.load_scene("pole")
    other.noise = scaled
    np.testing.assert_array_equal(other.noise.initial_velocity_std, scaled.initial_velocity_std)
    with pytest.raises(pchekov.Error, match="camera_position_std"):
        pchekov.NoiseModel(np.ones(7), np.ones(7), np.ones(7), camera_position_std=0)
    with pytest.raises(ValueError, match=r"acceleration_psd: expected a float64 array of shape \(7,\)"):
        pchekov.NoiseModel(np.ones(7), np.ones(7), np.ones(6))
    with pytest.raises(pchekov.Error):
        other.noise = pchekov.NoiseModel.default(6)  # the wrong size for this arm


def test_end_effector(robot):
    pose = robot.end_effector_pose(START)
    assert pose.shape == (4, 4)
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)
    jacobian = robot.end_effector_jacobian(START)
    assert jacobian.shape == (6, 7)
    # the linear rows are the derivative of the site's position
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        fd = (robot.end_effector_pose(START + dq)[:3, 3] -
              robot.end_effector_pose(START - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(jacobian[:3, i], fd, atol=1e-7)


def test_collision_matches_signed_distance(robot, checker):
    rng = np.random.default_rng(1)
    colliding = 0
    for _ in range(200):
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        d = checker.signed_distance(q)
        if abs(d) < 1e-3:
            continue  # too close to contact for the two tests to be compared
        hit = checker.in_collision(q)
        assert hit == (d < 0), (q, d)
        assert bool(checker.colliding_pairs(q)) == hit
        assert (checker.why_invalid(q) != "") == hit
        colliding += hit
    assert 0 < colliding < 200  # both kinds were seen


def test_demo_start_and_goal_are_free(checker):
    for q in (START, GOAL):
        assert not checker.in_collision(q)
        assert checker.why_invalid(q) == ""
        assert 0 < checker.signed_distance(q) <= checker.max_query_distance


def test_distance_gradient_matches_finite_differences(checker):
    d, gradient = checker.signed_distance_gradient(START)
    assert d == checker.signed_distance(START)
    assert gradient.shape == (7,) and gradient.dtype == np.float64
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        fd = (checker.signed_distance(START + dq) - checker.signed_distance(START - dq)) / (2 * h)
        assert abs(gradient[i] - fd) < 1e-4 * max(1, abs(fd)), (i, gradient[i], fd)
    closest = min(checker.proximities(START), key=lambda p: p["distance"])
    assert closest["distance"] == d
    np.testing.assert_array_equal(closest["gradient"], gradient)


def test_check_edge(robot, checker):
    edge = checker.check_edge(START, START, 0.01)
    assert edge.valid and edge.first_hit == -1 and edge.states_checked >= 1
    # from the free start to a colliding configuration: invalid, with a hit in [0, 1]
    rng = np.random.default_rng(2)
    while True:
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        if checker.in_collision(q):
            break
    edge = checker.check_edge(START, q, resolution=0.01)
    assert not edge and 0 <= edge.first_hit <= 1
    finer = checker.check_edge(START, q, resolution=0.005)
    assert finer.states_checked >= edge.states_checked


def test_wrong_shapes_and_types_name_the_argument(checker):
    with pytest.raises(ValueError, match=r"^q: expected a float64 array of shape \(7,\), got shape \(3,\)$"):
        checker.in_collision(np.zeros(3))
    with pytest.raises(ValueError, match=r"got shape \(1, 7\)"):
        checker.in_collision(np.zeros((1, 7)))
    with pytest.raises(TypeError, match=r"^q: expected a float64 array of shape \(7,\), got dtype <U1$"):
        checker.in_collision(np.array(["a"] * 7))
    with pytest.raises(TypeError, match=r"^b: expected"):
        checker.check_edge(START, None)
    # lists and integer arrays are numbers too
    assert checker.in_collision(list(START)) == checker.in_collision(START)
    assert isinstance(checker.signed_distance(np.zeros(7, dtype=np.int32)), float)


def test_sample_queries_match_the_cli(checker):
    queries = pchekov.sample_queries(checker, 2, seed=3)
    expected = json.loads(cli("queries", "--scene", "pole", "--count", 2, "--seed", 3).stdout)
    assert len(queries) == 2
    for (start, goal), e in zip(queries, expected):
        assert start.shape == (7,) and goal.dtype == np.float64
        np.testing.assert_array_equal(start, e["start"])
        np.testing.assert_array_equal(goal, e["goal"])
        assert not checker.in_collision(start) and not checker.in_collision(goal)
    with pytest.raises(pchekov.Error, match="^count: must be >= 1, got 0$"):
        pchekov.sample_queries(checker, 0)
