"""Shared fixtures: the pole scene, a small cached roadmap, the demo's query planned once by the
Python module and once by the CLI (build/pchekov), with the same settings."""
import json
import os
import pathlib
import re
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import pchekov

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("PCHEKOV_BUILD", ROOT / "build"))
CLI = BUILD / "pchekov"
# the C++ tests' cache (tests/planning_scene.h): a 300-milestone roadmap, built once
CACHE = os.environ.get("PCHEKOV_TEST_CACHE", "/tmp/pchekov_test_cache")
NODES = 300
# fields that differ between two runs of the same plan or batch: wall-clock times and file names
TIMES = {"timings", "seconds", "planning_seconds", "risk_seconds", "plan"}


def demo_query():
    """The start and goal of tools/demo.sh."""
    text = (ROOT / "tools" / "demo.sh").read_text()
    start, goal = (re.search(r'^%s="([^"]+)"' % k, text, re.M).group(1) for k in ("start", "goal"))
    return start, goal


START_TEXT, GOAL_TEXT = demo_query()
START = np.array([float(x) for x in START_TEXT.split(",")])
GOAL = np.array([float(x) for x in GOAL_TEXT.split(",")])


def cli(*args, check=True):
    """Runs build/pchekov; returns the completed process (stdout and stderr as text)."""
    done = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)
    if check and done.returncode not in (0, 5):
        raise AssertionError("pchekov %s failed (%d): %s" % (args, done.returncode, done.stderr))
    return done


def cli_error(*args):
    """The one-line error message of a failing CLI command, without its 'pchekov: error: '."""
    done = cli(*args, check=False)
    assert done.returncode == 1, done
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("pchekov: error: "), line
    return line[len("pchekov: error: "):]


def without_times(value):
    """A JSON value with the wall-clock and file-name fields removed, at any depth."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items() if k not in TIMES}
    if isinstance(value, list):
        return [without_times(v) for v in value]
    return value


def interrupted(call, after=0.5):
    """Seconds from a SIGINT sent `after` seconds into call() to its KeyboardInterrupt."""
    # Python's own handler, also when the tests were started with SIGINT ignored (a shell's
    # background job), where Python installs none
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(after, os.kill, (os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    return time.monotonic() - start - after


def load_json(path):
    return json.loads(pathlib.Path(path).read_text())


@pytest.fixture(scope="session")
def robot():
    return pchekov.load_scene("pole")


@pytest.fixture(scope="session")
def checker(robot):
    return pchekov.CollisionChecker(robot)


@pytest.fixture(scope="session")
def planner(checker):
    return pchekov.Planner(checker, roadmap_nodes=NODES, cache_dir=CACHE)


@pytest.fixture(scope="session")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("pchekov")


def plan_both(planner, tmp, deterministic):
    """The demo's query planned by Python and by the CLI, without time limits (so that the
    machine's load cannot change the plans)."""
    name = "chekov" if deterministic else "pchekov"
    path = tmp / ("cli_%s.json" % name)
    cli("plan", "--scene", "pole", "--start", START_TEXT, "--goal", GOAL_TEXT,
        "--roadmap-nodes", NODES, "--cache-dir", CACHE, "--no-time-limit", "--out", path,
        *(["--deterministic"] if deterministic else []))
    plan = planner.plan(START, GOAL, deterministic=deterministic, time_limit=None)
    return plan, path


@pytest.fixture(scope="session")
def pchekov_plans(planner, tmp):
    """(Python's p-Chekov plan, the CLI's plan file) of the demo's query."""
    return plan_both(planner, tmp, deterministic=False)


@pytest.fixture(scope="session")
def chekov_plans(planner, tmp):
    """(Python's deterministic Chekov plan, the CLI's plan file) of the demo's query."""
    return plan_both(planner, tmp, deterministic=True)


@pytest.fixture(scope="session")
def plan(pchekov_plans):
    return pchekov_plans[0]
