"""provenance.json: the code, libraries and machine of every sitting; the fingerprint that tells
which component differs; rerun= explaining a difference."""
import json
import shutil
import subprocess

import pytest

from curriculum import provenance
from tests.cli import ROOT, TINY_SINGLE, run


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("prov") / "run"
    res = run(TINY_SINGLE + [f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def git(root, *args):
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout


def test_a_run_records_its_commit_libraries_machine_and_fingerprint(tiny):
    (entry,) = json.loads((tiny / "provenance.json").read_text())["sittings"]
    assert entry["code"]["commit"] == git(ROOT, "rev-parse", "HEAD").strip()
    dirty = bool(git(ROOT, "diff", "HEAD", "--", provenance.RESULTS)
                 or git(ROOT, "ls-files", "--others", "--exclude-standard", "--", *provenance.MADE_OF, provenance.RESULTS))
    assert entry["code"]["dirty"] is dirty and (entry["code"]["diff"] is not None) is dirty
    import mujoco
    import torch
    assert entry["packages"]["mujoco"] == mujoco.__version__ and entry["packages"]["torch"] == torch.__version__
    assert set(provenance.PACKAGES) == set(entry["packages"])
    assert "avx2" in entry["cpu"]["flags"] or entry["cpu"]["machine"] != "x86_64"
    assert entry["threads"] == {"torch": 1, "torch_interop": torch.get_num_interop_threads(), "mujoco": 2}
    assert sorted(entry["fingerprint"]) == sorted(["physics/2v0", "episode/2v0", "physics/2v2", "episode/2v2",
                                                   "torch/ppo", "torch/reinforce", "learning/ppo", "learning/reinforce",
                                                   "learning/ppo.fused"])
    summary = json.loads((tiny / "summary.json").read_text())["provenance"]
    assert summary["code"] == {k: v for k, v in entry["code"].items() if k != "diff"}
    assert summary["fingerprint"] == entry["fingerprint"]


def test_the_dirty_flag_and_diff_follow_a_tracked_file_and_an_untracked_config_or_module(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    git(tmp_path, "add", "a.py")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "a")
    clean = provenance.code(tmp_path)
    assert clean["commit"] == git(tmp_path, "rev-parse", "HEAD").strip() and clean["dirty"] is False
    (tmp_path / "notes.txt").write_text("y = 2\n")  # untracked, and neither a config nor a module
    assert provenance.code(tmp_path)["dirty"] is False
    (tmp_path / "docs" / "results").mkdir(parents=True)  # a published result, tracked, then published again
    (tmp_path / "docs" / "results" / "eval.csv").write_text("1\n")
    git(tmp_path, "add", "docs")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "published")
    (tmp_path / "docs" / "results" / "eval.csv").write_text("2\n")
    assert provenance.code(tmp_path)["dirty"] is False  # results are not the code that made them
    (tmp_path / "docs" / "results" / "made.py").write_text("z = 3\n")  # an untracked module among results
    assert provenance.code(tmp_path)["dirty"] is False
    (tmp_path / "a.py").write_text("x = 2\n")
    changed = provenance.code(tmp_path)
    assert changed["dirty"] is True and "-x = 1\n+x = 2" in changed["diff"] and "eval.csv" not in changed["diff"]
    assert "untracked" not in changed
    git(tmp_path, "checkout", "-q", "a.py")
    (tmp_path / "conf" / "reward").mkdir(parents=True)  # a preset not yet committed, which a run can compose
    (tmp_path / "conf" / "reward" / "tuned.yaml").write_text("terms: {first_touch: {weight: 2.5}}\n")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "new.py").write_text("w = 4")  # a module the code may import; no newline at its end
    added = provenance.code(tmp_path)
    assert added["dirty"] is True and added["untracked"] == ["conf/reward/tuned.yaml", "pkg/new.py"]
    assert "+++ b/conf/reward/tuned.yaml\n@@ -0,0 +1,1 @@\n+terms: {first_touch: {weight: 2.5}}\n" in added["diff"]
    assert added["diff"].endswith("+++ b/pkg/new.py\n@@ -0,0 +1,1 @@\n+w = 4\n")
    assert "notes.txt" not in added["diff"] and "made.py" not in added["diff"]
    assert provenance.code(tmp_path / "notes.txt")["commit"] is None  # not a checkout: said so


def fingerprint_cli(*args):  # a process of its own, forked from tests/forkserver.py's server
    return run(["results.fingerprint", *args], script="-m", timeout=300)


def test_the_fingerprint_is_equal_in_two_processes_and_across_mujoco_threads_and_names_what_differs(tiny, tmp_path):
    first = fingerprint_cli("--json", "--threads", "1")
    assert first.returncode == 0, first.stderr[-2000:]
    printed = json.loads(first.stdout)
    # a source (a REINFORCE run) whose last sitting computed the same but for torch/reinforce and
    # PPO's entries: the second process, at two MuJoCo threads, must print the same fingerprint,
    # blame the run's own agent, and name PPO's aside
    src = tmp_path / "source"
    shutil.copytree(tiny, src)
    record = json.loads((src / "provenance.json").read_text())
    record["sittings"][-1]["fingerprint"] = {**printed, "torch/reinforce": "0" * 16, "learning/ppo": "0" * 16}
    (src / "provenance.json").write_text(json.dumps(record))
    second = fingerprint_cli(str(src), "--json", "--threads", "2", "--torch-threads", "1")
    assert second.returncode == 1, second.stderr[-2000:]
    lines = second.stdout.splitlines()
    assert json.loads(lines[0]) == printed
    assert lines[-1] == ("fingerprint: differs in torch/reinforce: torch computes differently here; "
                         "learning/ppo also differs, which the run does not compute with")
    assert lines[1].startswith(f"against {src}'s last sitting (")
    record["sittings"][-1]["fingerprint"]["torch/reinforce"] = printed["torch/reinforce"]  # PPO's alone: the same
    (src / "provenance.json").write_text(json.dumps(record))
    third = fingerprint_cli(str(src), "--threads", "2")
    assert third.returncode == 0, third.stdout[-2000:]
    assert third.stdout.splitlines()[-1].startswith("fingerprint: all 6 entries the run computes with are equal")


def test_the_fingerprint_of_a_run_made_here_is_all_equal_and_bad_input_is_one_line(tiny, capsys, tmp_path):
    from results.fingerprint import main
    assert main([str(tiny)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("fingerprint: all 6 entries the run computes with")
    old = tmp_path / "old"  # made before the learning entries: the six it records are compared
    shutil.copytree(tiny, old)
    record = json.loads((old / "provenance.json").read_text())
    for name in ("learning/ppo", "learning/reinforce", "learning/ppo.fused"):
        del record["sittings"][-1]["fingerprint"][name]
    (old / "provenance.json").write_text(json.dumps(record))
    assert main([str(old)]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last == ("fingerprint: the 5 entries the run's sitting records and computes with are equal, but it "
                    "predates learning/reinforce: whether the learners' updates (torch and numpy) agree is not "
                    "known from it (a rerun tells)")
    assert main([str(tiny / "missing")]) == 2
    assert capsys.readouterr().err == f"fingerprint: error: {tiny / 'missing'}: no such run directory\n"
    assert main([str(tiny), "--threads", "0"]) == 2
    assert "--threads 0: must be >= 1" in capsys.readouterr().err


def test_the_fingerprint_sees_one_ulp_in_the_physics_or_in_a_weight():
    from curriculum import fingerprint as f
    base = f.rollout(2)
    assert f.rollout(2) == base
    nudged = f.rollout(2, nudge=True)
    assert nudged["physics"] != base["physics"] and nudged["episode"] != base["episode"]
    assert f.networks("ppo") == f.networks("ppo") != f.networks("ppo", nudge=True)
    assert f.networks("reinforce") != f.networks("reinforce", nudge=True)
    assert f.learning("ppo") == f.learning("ppo") != f.learning("ppo", nudge=True)
    assert f.learning("reinforce") != f.learning("reinforce", nudge=True)
    fused = f.learning("ppo", extra={"fused": True})
    assert fused != f.learning("ppo") and fused != f.learning("ppo", nudge=True, extra={"fused": True})


def test_a_runs_fingerprint_entries_are_those_of_the_agents_it_learns_with():
    from curriculum.provenance import rests_on
    ppo_fused = {"agent": {"name": "ppo", "fused": True}, "opponent": {"agent": {}}}
    assert [e for e in ("physics/2v2", "torch/ppo", "learning/ppo", "learning/ppo.fused", "torch/reinforce")
            if rests_on(e, ppo_fused)] == ["physics/2v2", "torch/ppo", "learning/ppo.fused"]
    # an away learner of another kind brings its own entries; one of the same kind inherits fused
    away = {"agent": {"name": "ppo", "fused": True}, "opponent": {"agent": {"name": "reinforce"}}}
    assert rests_on("learning/reinforce", away) and rests_on("torch/reinforce", away)
    same = {"agent": {"name": "ppo", "fused": True}, "opponent": {"agent": {"lr": 1e-4}}}
    assert not rests_on("learning/ppo", same) and not rests_on("torch/reinforce", same)
    assert rests_on("learning/reinforce", None)  # no config to read: every entry counts


def test_rerun_says_what_differs_before_it_starts_and_that_the_rows_match(tiny, tmp_path):
    src = tmp_path / "source"
    shutil.copytree(tiny, src)
    record = json.loads((src / "provenance.json").read_text())
    record["sittings"][-1]["code"]["commit"] = "0" * 40
    here = set(record["sittings"][-1]["cpu"]["flags"])  # made on this machine: add two it lacks
    lacking = sorted({"avx512f", "amx_tile", "amx_bf16", "avx512_fp16", "avx10_2"} - here)[:2]
    record["sittings"][-1]["cpu"]["flags"] += lacking
    record["sittings"][-1]["environment"]["MKL_CBWR"] = "COMPATIBLE,STRICT"  # as if made under MKL's pinned path
    (src / "provenance.json").write_text(json.dumps(record))
    res = run([f"rerun={src}", f"hydra.run.dir={tmp_path / 'again'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.startswith("rerun:")]
    assert "commit 000000000000 ->" in lines[0] and f"this machine lacks {', '.join(lacking)}" in lines[0]
    assert "kernel environment" in lines[0]
    assert lines[1] == ("rerun: the source ran under other kernel settings; under the same: "
                        f"env MKL_CBWR=COMPATIBLE,STRICT python run.py rerun={src.resolve()}")
    assert lines[2:] == ["rerun: its 8 rows match the source's row for row (21 columns each)"]


def copy_with_a_longer_episode(tiny, src, row: int):
    """tiny copied to src, with episode `row`'s length (1-based) set to 999 in metrics.csv."""
    shutil.copytree(tiny, src)
    text = (src / "metrics.csv").read_text().splitlines()
    header, cells = text[0].split(","), text[row].split(",")
    cells[header.index("length")] = "999"
    (src / "metrics.csv").write_text("\n".join(text[:row] + [",".join(cells)] + text[row + 1:]) + "\n")


def test_rerun_names_the_first_differing_row_and_the_fingerprint_that_differs(tiny, tmp_path):
    src = tmp_path / "source"
    copy_with_a_longer_episode(tiny, src, 3)
    record = json.loads((src / "provenance.json").read_text())
    record["sittings"][-1]["fingerprint"]["torch/reinforce"] = "0" * 16  # the run's agent's
    (src / "provenance.json").write_text(json.dumps(record))
    res = run([f"rerun={src}", f"hydra.run.dir={tmp_path / 'again'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.startswith("rerun:")]
    assert lines[0] == "rerun: same code, libraries, instruction sets and threads as the source: its rows should match row for row"
    assert lines[1].startswith("rerun: row 3 (episode 3) is the first that differs (length 999 in the source, ")
    assert lines[1].endswith("1 of 8 rows differ")
    assert lines[2] == ("rerun: the fingerprints differ in torch/reinforce: torch computes differently on this machine "
                        "or library set")


def test_rerun_whose_torch_differs_under_other_kernel_settings_gives_the_command_with_them(tiny, tmp_path):
    from curriculum.rerun import after, kernel_settings
    src, out = tmp_path / "source", tmp_path / "again"
    copy_with_a_longer_episode(tiny, src, 1)
    shutil.copytree(tiny, out)
    record = json.loads((src / "provenance.json").read_text())
    record["sittings"][-1]["fingerprint"]["torch/reinforce"] = "0" * 16
    record["sittings"][-1]["environment"] = {"MKL_CBWR": "COMPATIBLE", "MUJOCO_GL": "disable"}
    (src / "provenance.json").write_text(json.dumps(record))
    mine = json.loads((out / "provenance.json").read_text())
    mine["sittings"][-1]["environment"] = {"MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}
    (out / "provenance.json").write_text(json.dumps(mine))
    lines = after(src, out)
    assert lines[0].startswith("rerun: row 1 (episode 1) is the first that differs (length 999 in the source")
    assert lines[1].startswith("rerun: the fingerprints differ in torch/reinforce: torch computes")
    assert lines[2] == ("rerun: the source ran under other kernel settings; under the same: "
                        f"env -u OMP_NUM_THREADS MKL_CBWR=COMPATIBLE MUJOCO_GL=disable python run.py rerun={src.resolve()}")
    same = {"environment": {"MKL_CBWR": "COMPATIBLE"}}
    assert kernel_settings(same, same, src) == []
    # a source made before the learning entries, agreeing on the rest: not blamed on the code alone
    record["sittings"][-1]["fingerprint"] = {k: v for k, v in mine["sittings"][-1]["fingerprint"].items()
                                             if not k.startswith("learning/")}
    record["sittings"][-1]["environment"] = mine["sittings"][-1]["environment"]
    record["sittings"][-1]["code"]["commit"] = "0" * 40
    (src / "provenance.json").write_text(json.dumps(record))
    assert after(src, out)[1] == ("rerun: the fingerprint entries the source records agree, but it predates "
                                  "learning/reinforce: the code, or what those would see, differs")


def test_reruns_started_in_the_same_second_get_a_directory_each(tmp_path, monkeypatch):
    from curriculum import rerun
    monkeypatch.setattr(rerun.time, "strftime", lambda fmt: "2026-12-21/15-01-45")
    made = [rerun.fresh_dir(tmp_path) for _ in range(3)]
    assert [p.relative_to(tmp_path).as_posix() for p in made] == [
        "2026-12-21/15-01-45", "2026-12-21/15-01-45-2", "2026-12-21/15-01-45-3"]
    assert all(p.is_dir() and not any(p.iterdir()) for p in made)


def test_the_cross_cpu_mode_sets_mkls_branch_before_the_run_computes(tmp_path):
    out = tmp_path / "mode"
    res = run(TINY_SINGLE + ["agent=ppo", "agent.fused=true", "sim.cross_cpu=true", f"hydra.run.dir={out}"],
              env={"MKL_CBWR": ""})
    assert res.returncode == 0, res.stderr[-2000:]
    (entry,) = json.loads((out / "provenance.json").read_text())["sittings"]
    assert entry["environment"]["MKL_CBWR"] == "COMPATIBLE"
    # what MKL computed under it: the same torch digest as a process started with the variable set
    # (on these CPUs MKL's default branch gives another, so a run that set it too late would fail)
    compatible = json.loads(run(["results.fingerprint", "--json", "--threads", "2"], script="-m",
                                env={"MKL_CBWR": "COMPATIBLE"}).stdout)
    assert entry["fingerprint"]["torch/ppo"] == compatible["torch/ppo"]
    assert entry["fingerprint"]["learning/ppo.fused"] == compatible["learning/ppo.fused"]
    # its fingerprint, checked from a process without the variable, is computed in the mode too
    again = run(["results.fingerprint", str(out)], script="-m", env={"MKL_CBWR": ""})
    assert again.returncode == 0, again.stdout[-2000:]
    assert "entries the run computes with are equal" in again.stdout.splitlines()[-1]
    # bad input: one line each, exit 2, nothing written
    res = run(TINY_SINGLE + ["agent=ppo", "sim.cross_cpu=true", f"hydra.run.dir={tmp_path / 'unfused'}"])
    assert res.returncode == 2 and "sim.cross_cpu=true needs agent.fused=true" in res.stderr
    res = run(TINY_SINGLE + ["agent=ppo", "agent.fused=true", "sim.cross_cpu=true",
                             f"hydra.run.dir={tmp_path / 'avx2'}"], env={"MKL_CBWR": "AVX2"})
    assert res.returncode == 2 and "but the environment sets MKL_CBWR=AVX2" in res.stderr
    assert not (tmp_path / "unfused" / "metrics.csv").exists() and not (tmp_path / "avx2" / "metrics.csv").exists()


def test_a_process_keeps_the_mkl_branch_its_first_run_set(monkeypatch):
    from config_error import ConfigError
    from curriculum import kernels
    # the process's own environment stays as it was: later tests start programs from it
    monkeypatch.setattr(kernels.os, "environ", {k: v for k, v in kernels.os.environ.items() if k != "MKL_CBWR"})
    monkeypatch.setattr(kernels, "_first", None)
    kernels.pin(False)
    with pytest.raises(ConfigError, match="after a run in this process without it"):
        kernels.pin(True)
    monkeypatch.setattr(kernels, "_first", None)
    kernels.pin(True)
    assert kernels.os.environ["MKL_CBWR"] == "COMPATIBLE"
    kernels.pin(False)  # a later run without the mode runs under it, and provenance records it


def test_rerun_says_when_the_source_moved_between_kinds_of_cpu_and_whether_it_was_in_the_mode(tiny, tmp_path):
    from curriculum.rerun import before
    src = tmp_path / "moved"
    shutil.copytree(tiny, src)
    record = json.loads((src / "provenance.json").read_text())
    here = record["sittings"][-1]
    other = json.loads(json.dumps(here))
    other["cpu"]["flags"] = [f for f in other["cpu"]["flags"] if not f.startswith("avx512")] + ["sse4a"]
    record["sittings"] = [other, here]  # began on another CPU kind, resumed on this one
    (src / "provenance.json").write_text(json.dumps(record))
    assert before(src, here)[0] == ("rerun: the source ran in 2 sittings on 2 kinds of CPU; each part computed "
                                    "on its own CPU's kernels; compared with its last")
    config = src / ".hydra" / "config.yaml"
    config.write_text(config.read_text().replace("cross_cpu: false", "cross_cpu: true"))
    assert "cross_cpu: true" in config.read_text()
    assert before(src, here)[0] == ("rerun: the source ran in 2 sittings on 2 kinds of CPU; in the cross-CPU "
                                    "mode, so they computed alike; compared with its last")


def test_playing_finished_runs_pins_the_mode_when_one_of_them_was_made_in_it(monkeypatch):
    from curriculum import kernels
    for configs, pinned in (([{"sim": {"cross_cpu": False}}, None], False),
                            ([{"sim": {"cross_cpu": False}}, {"sim": {"cross_cpu": True}}], True)):
        monkeypatch.setattr(kernels.os, "environ", {})
        monkeypatch.setattr(kernels, "_first", None)
        kernels.pin_for_runs(configs)
        assert (kernels.os.environ.get("MKL_CBWR") == "COMPATIBLE") is pinned
