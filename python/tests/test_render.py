"""Risk videos and stills, as `pchekov render` makes them (small frames, to stay fast)."""
import struct

import pytest

import pchekov
from conftest import cli, cli_error, interrupted

SIZE = ["--width", 32, "--height", 24, "--fps", 4, "--hold", 0]


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_frames_equal_the_clis(pchekov_plans, tmp):
    _, cli_plan = pchekov_plans
    cli("render", "--plan", cli_plan, "--out", "%s/cli_frames/" % tmp, *SIZE)
    out = pchekov.render(pchekov.read_plan(str(cli_plan)), out="%s/py_frames/" % tmp, width=32,
                         height=24, fps=4, hold=0)
    frames = sorted((tmp / "py_frames").iterdir())
    assert out == {"video": str(tmp / "py_frames/frame_%05d.png"),
                   "summary": str(tmp / "py_frames.png"), "frames": len(frames)}
    assert len(frames) == len(list((tmp / "cli_frames").iterdir())) > 1
    for f in frames:
        assert f.read_bytes() == (tmp / "cli_frames" / f.name).read_bytes(), f.name
    assert (tmp / "py_frames.png").read_bytes() == (tmp / "cli_frames.png").read_bytes()
    assert png_size(frames[0]) == (32, 24)


def test_still_with_executions_and_a_comparison(robot, pchekov_plans, chekov_plans, tmp):
    plan, chekov = pchekov_plans[0], chekov_plans[0]
    batch = pchekov.execute(robot, plan, runs=2)
    out = pchekov.render(plan, batch, str(tmp / "still.png"), compare=chekov, robot=robot,
                         width=64, height=48)
    assert out == {"video": None, "summary": str(tmp / "still.png"), "frames": 0}
    assert png_size(tmp / "still.png") == (64, 48)


def test_render_errors_are_the_clis(pchekov_plans, tmp):
    plan, cli_plan = pchekov_plans
    with pytest.raises(pchekov.Error) as e:
        pchekov.render(plan, out=str(tmp / "x.gif"))
    assert "--" + str(e.value) == cli_error("render", "--plan", cli_plan, "--out", tmp / "x.gif")
    with pytest.raises(pchekov.Error) as e:
        pchekov.render(plan, out=str(tmp / "x.mp4"), width=33)
    assert str(e.value) == cli_error("render", "--plan", cli_plan, "--out", tmp / "x.mp4",
                                     "--width", 33)
    with pytest.raises(pchekov.Error, match="camera"):
        pchekov.render(plan, out=str(tmp / "y.png"), camera="nope")


def test_ctrl_c_stops_a_render_and_leaves_no_files(plan, tmp):
    folder = tmp / "stopped"
    call = lambda: pchekov.render(plan, out="%s/" % folder, width=320, height=240, fps=60)
    assert interrupted(call, after=1.0) < 2.0
    assert not folder.exists() and not (tmp / "stopped.png").exists()
