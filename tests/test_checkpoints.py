"""Checkpoints read without running code (curriculum/checkpoint.py), checked before use, and a
shared run directory's other files read as data."""
import io
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch

from curriculum import checkpoint as checkpoints
from curriculum.run_dir import RunDirError
from results.convert_checkpoints import same
from tests.cli import TINY_SINGLE, run

# a one-job study (results.status lists a study's jobs): Env 2, 8 episodes
STUDY = ["+experiment=paper_env2", "agent=ppo", "reward=sparse", "seed=0", *TINY_SINGLE[1:]]


class Evil:
    """Unpickling this runs a shell command: what a hostile checkpoint would hold."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A tiny one-job study (run.py -m), so results.status can read it, and its run directory."""
    sweep = tmp_path_factory.mktemp("ck") / "study"
    res = run(["-m", *STUDY, f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (job,) = [c.parents[1] for c in sweep.rglob(".hydra/config.yaml")]
    return sweep, job


def snapshot(d: Path) -> dict:
    return {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def copy_run(study, tmp_path) -> Path:
    sweep, job = study
    out = tmp_path / "study" / job.relative_to(sweep)
    shutil.copytree(job, out)
    return out


def readers(sweep: Path, job: Path, tmp_path: Path) -> dict:
    """Every command that opens a run's checkpoint, as a user types it."""
    return {
        "resume": ([f"resume={job}"], "run.py"),
        "rerun": ([f"rerun={job}", f"hydra.run.dir={tmp_path / 'rerun'}"], "run.py"),
        "replay": ([str(job), "--episodes", "1", "--no-video", "--out", str(tmp_path / "replay")], "replay.py"),
        "probe": (["results.probe", str(job), "--episodes", "2"], "-m"),
        "status": (["results.status", *STUDY, f"hydra.sweep.dir={sweep}"], "-m"),
    }


def assert_refused(res, *words):
    assert res.returncode == 2, (res.stdout[-500:], res.stderr[-2000:])
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in res.stderr, res.stderr[-2000:]
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("reader", ["resume", "rerun", "replay", "probe", "status"])
def test_a_checkpoint_whose_pickle_runs_code_is_refused_and_never_runs(study, tmp_path, reader):
    job = copy_run(study, tmp_path)
    marker = tmp_path / "pwned"
    torch.save({"format": 3, "x": Evil(marker)}, job / checkpoints.CHECKPOINT)
    if reader == "status":
        (job / "summary.json").unlink()  # a stopped job: status reads how far its checkpoint got
    before = snapshot(job)
    args, script = readers(tmp_path / "study", job, tmp_path)[reader]
    res = run(args, script=script)
    assert_refused(res, "last.pt", "pickle")
    assert not marker.exists()
    assert snapshot(job) == before


def broken(kind: str, good: dict, path: Path) -> None:
    if kind == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[:len(data) // 2])
    elif kind == "no_agent":
        path.write_bytes(checkpoints.to_bytes({k: v for k, v in good.items() if k not in ("format", "agent")}))
    elif kind == "format_99":
        torch.save(checkpoints.encode({**good, "format": 99}), path)
    elif kind == "episodes_text":
        path.write_bytes(checkpoints.to_bytes({**{k: v for k, v in good.items() if k != "format"},
                                               "progress": {**good["progress"], "episodes": "8"}}))
    elif kind == "other_layout":
        path.write_bytes(checkpoints.to_bytes({**{k: v for k, v in good.items() if k != "format"},
                                               "layout": {**good["layout"], "dim": good["layout"]["dim"] + 4}}))


@pytest.mark.parametrize("kind,words", [("truncated", ["corrupt"]), ("no_agent", ["no 'agent'"]),
                                        ("format_99", ["format 99", "format 4"]),
                                        ("episodes_text", ["progress.episodes", "expected int"]),
                                        ("other_layout", ["observation layout"])])
@pytest.mark.parametrize("reader", ["resume", "replay"])
def test_a_malformed_checkpoint_is_one_line_and_changes_nothing(study, tmp_path, kind, words, reader):
    job = copy_run(study, tmp_path)
    path = job / checkpoints.CHECKPOINT
    broken(kind, checkpoints.read(path, "test"), path)
    before = snapshot(job)
    args, script = readers(tmp_path / "study", job, tmp_path)[reader]
    res = run(args, script=script)
    assert_refused(res, "last.pt", *words)
    assert snapshot(job) == before


def test_a_format_3_checkpoint_converts_and_then_plays_the_same_episodes(study, tmp_path):
    """An old checkpoint (numpy pickled as objects, no layout) is refused with the way out; the
    conversion command rewrites it, and the policy it holds plays what it played before."""
    from curriculum.evaluation import play_episodes, saved_policy
    job = copy_run(study, tmp_path)
    path = job / checkpoints.CHECKPOINT
    new = checkpoints.read(path, "test")
    old = {k: v for k, v in new.items() if k != "layout"} | {"format": 3}
    torch.save(old, path)  # as format 3 wrote it: numpy arrays and scalars pickled
    with pytest.raises(RunDirError, match="convert_checkpoints"):
        saved_policy(job)
    res = run(["results.convert_checkpoints", str(tmp_path / "study")], script="-m")
    assert res.returncode == 0 and "1 converted" in res.stdout, res.stderr[-2000:]
    assert same(checkpoints.read(path, "test"), new)
    cfg, env, agent = saved_policy(job)
    played = play_episodes(agent, env, cfg.sim, 3, 123, True, np.random.default_rng(5))
    cfg0, env0, agent0 = saved_policy(job)
    agent0.load_state_dict(old["agent"])  # the unconverted state, trusted here, as the old reader took it
    before = play_episodes(agent0, env0, cfg0.sim, 3, 123, True, np.random.default_rng(5))
    for a, b in zip(played, before):
        assert np.array_equal(a, b)
    again = run(["results.convert_checkpoints", str(tmp_path / "study")], script="-m")
    assert again.returncode == 0 and "0 converted, 1 already" in again.stdout


def test_encoding_round_trips_bit_for_bit_and_refuses_what_needs_pickle(tmp_path):
    rng = np.random.default_rng(3)
    state = {"a": rng.normal(size=(3, 2)), "i": np.arange(4), "b": np.array([True, False]),
             "zero_d": np.array(0.5), "scalar": np.float64(np.pi), "rng": rng.bit_generator.state,
             "t": torch.randn(2), "nested": [(1, 2.5, "x", None)], "nan": np.array([np.nan])}
    back = checkpoints.decode(torch.load(io.BytesIO(checkpoints.to_bytes(state)), weights_only=True))
    assert same({k: v for k, v in back.items() if k != "format"}, state)
    assert type(back["scalar"]) is np.float64 and back["zero_d"].shape == ()

    @dataclass
    class Opaque:
        x: int = 1
    with pytest.raises(TypeError, match=r"checkpoint\.deep\[0\].*Opaque"):
        checkpoints.encode({"deep": [Opaque()]})
    with pytest.raises(TypeError, match="object array"):
        checkpoints.encode({"o": np.array([{}], dtype=object)})


def test_a_run_file_that_points_outside_its_directory_is_not_read(study, tmp_path):
    job = copy_run(study, tmp_path)
    secret = tmp_path / "elsewhere.yaml"
    secret.write_text((job / ".hydra" / "config.yaml").read_text())
    (job / ".hydra" / "config.yaml").unlink()
    (job / ".hydra" / "config.yaml").symlink_to(secret)
    for args, script in ((["compare.py", str(tmp_path / "study"), "--out", str(tmp_path / "cmp")], "compare.py"),
                         ([str(job), "--episodes", "1", "--no-video"], "replay.py")):
        res = run(args[1:] if script == "compare.py" else args, script=script)
        assert_refused(res, "points outside its run directory")


def test_a_finished_runs_whole_checkpoint_trims_to_its_policies_which_play_the_same_episodes(study, tmp_path):
    """A run finished before the trim (its checkpoint whole: moments, a partial rollout):
    results.trim_checkpoints rewrites it as a run finished now would have, playing as before."""
    from curriculum.evaluation import play_episodes, saved_policy
    from tests.test_agents import step
    job = copy_run(study, tmp_path)
    path = job / checkpoints.CHECKPOINT
    ck = checkpoints.read(path, "test")
    assert ck["policy_only"] and ck["agent"]["buf"] is None  # this version trims at the end itself
    cfg, env, agent = saved_policy(job)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(agent.num_envs, 2, ck["layout"]["dim"])).astype(np.float32)
    for _ in range(agent.cfg.rollout_steps + 3):  # an update (moments), then a partial rollout
        step(agent, obs, agent.act(obs), rng.normal(size=agent.num_envs), np.zeros(agent.num_envs, bool))
    whole = {k: v for k, v in ck.items() if k not in ("format", "policy_only")} | {"agent": agent.state_dict()}
    assert whole["agent"]["opt"]["state"] and whole["agent"]["cursor"] == 3
    checkpoints.save(job, whole)
    size = path.stat().st_size
    res = run(["results.trim_checkpoints", str(tmp_path / "study")], script="-m")
    assert res.returncode == 0 and "1 trimmed, 0 left" in res.stdout, res.stderr[-2000:]
    kept = checkpoints.read(path, "test")
    assert kept["policy_only"] and kept["agent"]["buf"] is None and kept["agent"]["opt"]["state"] == {}
    assert path.stat().st_size < size and same(kept["agent"]["actor"], whole["agent"]["actor"])
    cfg1, env1, trimmed = saved_policy(job)
    played = [play_episodes(a, env, cfg.sim, 3, 123, False, np.random.default_rng(5)) for a in (agent, trimmed)]
    for a, b in zip(*played):
        assert np.array_equal(a, b)
    again = run(["results.trim_checkpoints", str(tmp_path / "study")], script="-m")
    assert again.returncode == 0 and "0 trimmed, 1 left as they were" in again.stdout
    missing = run(["results.trim_checkpoints", str(tmp_path / "nowhere")], script="-m")
    assert missing.returncode == 2 and "nowhere: no such directory" in missing.stderr
