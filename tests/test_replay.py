"""replay.py: trajectory pictures from a run's checkpoint, and videos where MuJoCo can render."""
import ctypes.util
import os
import re
import subprocess
import sys

import pytest

from tests.cli import ROOT, TINY_SINGLE, run


def replay(args, gl):
    env = {**os.environ, "MUJOCO_GL": gl}
    return subprocess.run([sys.executable, "replay.py", *map(str, args)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    res = run(TINY_SINGLE + ["env.time_limit=0.5", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def test_pictures_are_written_and_without_gl_one_line_says_how_to_get_videos(tiny, tmp_path):
    res = replay([tiny, "--episodes", 2, "--out", tmp_path, "--defenders", 1], gl="disable")
    assert res.returncode == 3, res.stderr[-2000:]
    assert [p.name for p in sorted(tmp_path.iterdir())] == ["episode_0.png", "episode_1.png"]
    assert all(p.stat().st_size > 10_000 for p in tmp_path.iterdir())
    lines = [line for line in res.stderr.splitlines() if line.startswith("replay.py:")]
    assert len(lines) == 1 and "apt-get install libosmesa6" in lines[0] and "MUJOCO_GL=osmesa" in lines[0]
    assert "1 defender(s)" not in res.stdout  # titles are in the pictures, the stdout names the files
    assert res.stdout.count("wrote") == 2
    res = replay([tiny, "--episodes", 1, "--out", tmp_path / "png", "--no-video"], gl="disable")
    assert res.returncode == 0 and (tmp_path / "png" / "episode_0.png").exists()


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None, reason="libosmesa6 is not installed")
def test_with_osmesa_a_video_has_a_frame_every_k_steps(tiny, tmp_path):
    import imageio.v2 as imageio
    res = replay([tiny, "--episodes", 1, "--out", tmp_path, "--frame-every", 5, "--size", "160x120"], gl="osmesa")
    assert res.returncode == 0, res.stderr[-2000:]
    steps = int(re.search(r"after (\d+) steps", res.stdout).group(1))
    frames = imageio.mimread(tmp_path / "episode_0.gif")
    assert len(frames) == 1 + steps // 5
    assert frames[0].shape[:2] == (120, 160) and frames[0].std() > 0  # a picture, not a blank


@pytest.mark.parametrize("args,needle", [
    (["{tmp}/nope"], "no such run directory"),
    (["{run}", "--defenders", "5"], "--defenders 5: allowed 0..2"),
    (["{run}", "--checkpoint", "{tmp}/bad.pt"], "is corrupt"),
    (["{run}", "--size", "big"], "--size big: expected WIDTHxHEIGHT"),
])
def test_bad_input_is_one_clear_error(tiny, tmp_path, args, needle):
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    res = replay([a.format(tmp=tmp_path, run=tiny) for a in args], gl="disable")
    assert res.returncode == 2 and needle in res.stderr, res.stderr[-1000:]
