"""Every command line in the code blocks of the guide (README.md), the reference pages (docs/reference/)
and the results report (docs/results/README.md) runs as written, at a tiny budget.

Each distinct command line is a test of its own (a line two pages repeat runs once), so
pytest-xdist spreads them over the cores. They run in a scratch copy of the project (symlinks to
the code, a copy of conf/ whose stage lengths and trial counts are shrunk), one per test process;
no command reads what another wrote (compare.py commands read the committed docs/results/).
Appended overrides shrink episodes (env.time_limit) and evaluations and keep single runs in
directories of their own; a sweep over seeds plays its first seed (the other axes stay). The
joblib launcher's options (a way to spread jobs over processes, not what a job computes) run as
written in the first command that has them; elsewhere they are dropped and the jobs run in the
test's process, and a command that is then another's twin as it runs (a stage length it sets
is shrunk to the 2 episodes the configs' are) is that one's check.
Synopsis lines (with <placeholders> or [options]) are not runnable and are skipped, as is
the SLURM line (no cluster here; the same line with submitit_local runs), the Ray line (it joins a
running cluster: tests/test_ray.py starts one), the lines marked "the study loop", which
tests/test_studies.py runs unshrunk, and the report's compare.py lines that write a committed
table, which tests/test_committed_tables.py runs and checks number for number.
"""
import os
import re
import shutil
import subprocess
import sys

import pytest

from tests import forkserver
from tests.cli import DOC_PAGES, ROOT, doc_lines
from tests.test_committed_tables import COMPARISONS

# evaluation off: a command whose own budget is large (a searched stage length) stays fast
TINY = ["env.time_limit=0.25", "sim.num_envs=4", "eval.every=0", "progress=false"]
SHRINK = [(r"\bmax_episodes: \d+", "max_episodes: 2"), (r"\btotal_episodes: \d+", "total_episodes: 6"),
          (r"\bmin_episodes: \d+", "min_episodes: 0"), (r"\bepisodes: \d+", "episodes: 2"),
          (r"\bn_trials: \d+", "n_trials: 2"),
          (r"range\(\d+, \d+, \d+\)", "range(0, 3)"), (r"seed: range\(\d+\)", "seed: range(1)")]
JOBLIB = " hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1"


def readme_commands():
    lines = doc_lines()
    commands, i = [], 0
    while i < len(lines):
        if re.match(r"    python (run|compare|replay)\.py", lines[i]):
            cmd = lines[i].strip()
            while cmd.endswith("\\"):
                i += 1
                cmd = cmd[:-1].rstrip() + " " + lines[i].strip()
            if "# the study loop" not in cmd:  # tests/test_studies.py runs those as written
                commands.append(cmd.split("  #")[0].strip())
        i += 1
    return commands


def scratch_project(tmp):
    for p in ROOT.iterdir():
        if p.name not in ("conf", "runs", ".git", ".venv") and not p.name.startswith("."):
            (tmp / p.name).symlink_to(p)
    shutil.copytree(ROOT / "conf", tmp / "conf")
    for y in (tmp / "conf").rglob("*.yaml"):
        text = y.read_text()
        for pattern, repl in SHRINK:
            text = re.sub(pattern, repl, text)
        y.write_text(text)


def runnable_commands():
    """The command lines that run here, in doc order, each once: a line two pages repeat is one check,
    and the report's compare.py lines that write a committed table run in tests/test_committed_tables.py
    (which also checks their numbers)."""
    committed = {cmd for cmd, _ in COMPARISONS}
    lines = [c for c in readme_commands() if not re.search(r"<\w|\[", c)
             and "submitit_slurm" not in c and c not in committed
             and "hydra/launcher=ray" not in c]  # tests/test_ray.py starts a cluster for that one
    first = next(c for c in lines if JOBLIB in c)
    twins = {}  # what a command runs here -> the command
    for c in lines:
        runs = c if c == first else c.replace(JOBLIB, "")
        runs = re.sub(r" curriculum\.stages\.\w+\.episodes=\d+", "", re.sub(r"\bseed=(\d+),[\d,]+", r"seed=\1", runs))
        twins.setdefault(runs, c if c == first else c.replace(JOBLIB, ""))
    return list(twins.values())


COMMANDS = runnable_commands()


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """One scratch project per test process (pytest-xdist gives each worker its own)."""
    tmp = tmp_path_factory.mktemp("readme")
    scratch_project(tmp)
    return tmp


def test_the_docs_hold_their_runnable_commands():
    assert len(COMMANDS) >= 20, COMMANDS
    assert len(COMMANDS) == len(set(COMMANDS))


@pytest.mark.parametrize("k", range(len(COMMANDS)), ids=lambda k: f"{k:02d}:" + " ".join(COMMANDS[k].split()[1:4]))
def test_a_doc_command_line_runs(k, scratch):
    cmd = COMMANDS[k]
    env = {**os.environ, "MUJOCO_GL": "disable"}
    args = subprocess.run(["bash", "-c", f"printf '%s\\n' {cmd}"], capture_output=True, text=True).stdout.split("\n")
    args = [a for a in args if a]  # the shell's own word splitting and quotes, as a user's shell does
    assert args[0] == "python"
    if args[1] in ("run.py",):
        args = [re.sub(r"^seed=(\d+),[\d,]+$", r"seed=\1", a) for a in args] + TINY
        # a stage length the command sets (or searches) is shrunk by a later override of it
        args += sorted({f"{key}=2" for key in re.findall(r"(curriculum\.stages\.\w+\.episodes)=", cmd)})
        if "-m" in args:
            if "optuna" in cmd or "search=" in cmd:
                args.append("hydra.sweeper.n_trials=2")
            if not any(a.startswith("hydra.sweep.dir=") for a in args) and "+experiment=" not in cmd:
                args.append(f"hydra.sweep.dir=runs/readme/{k}")
        else:
            args.append(f"hydra.run.dir=runs/readme/{k}")
    elif args[1] == "compare.py":  # its table and plots to the scratch dir, not into docs/
        args += ["--out", f"runs/readme/{k}"]
    res = forkserver.run(args[1:], cwd=scratch, env=env, timeout=900)
    assert res.returncode == 0, f"doc command failed: {cmd}\n{res.stderr[-2500:]}"


def test_every_reference_page_is_read_and_every_link_between_pages_resolves():
    pages = {str(p.relative_to(ROOT)) for p in (ROOT / "docs" / "reference").glob("*.md")} - {"docs/reference/README.md"}
    assert pages <= set(DOC_PAGES), sorted(pages - set(DOC_PAGES))
    broken = []
    for page in DOC_PAGES + ["docs/reference/README.md"]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", (ROOT / page).read_text()):
            if "://" not in target and not ((ROOT / page).parent / target).exists():
                broken.append(f"{page}: {target}")
    assert not broken, broken
