"""Running stepwise's command-line programs the way a user does, each in a process of its own
(forked from tests/forkserver.py's server, which has done the imports)."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the guide, the reference pages and the results report, in the order their commands run
DOC_PAGES = ["README.md", *(f"docs/reference/{p}.md" for p in ("env", "reward", "curriculum", "agent", "run", "logger",
                                                                "launcher", "tuning", "compare", "benchmarks")),
             "docs/results/README.md"]


def doc_lines():
    """Every line of the documentation pages, in DOC_PAGES order."""
    return [line for page in DOC_PAGES for line in (ROOT / page).read_text().splitlines()]
# one short stage on the 2v2 task: a few seconds per run
TINY_SINGLE = ["curriculum=single", "curriculum.stages.train.episodes=8", "env.time_limit=1.0", "sim.num_envs=4",
               "eval.every=4", "eval.episodes=2", "progress=false"]
# PPO where a test checks plumbing (resume, schedules, launchers), not learning: 4 gradient
# passes an update instead of the default 64
FEW_EPOCHS = ["agent.epochs=2", "agent.minibatches=2"]


def run(args, script="run.py", timeout=600, env=None):
    """`python <script> <args>` in the project (script "-m": args[0] is a module), as subprocess.run
    with capture_output and text would give it."""
    from tests import forkserver
    return forkserver.run([script, *args], cwd=ROOT, env={**os.environ, "MUJOCO_GL": "disable", **(env or {})},
                          timeout=timeout)


def start(args, script="run.py", env=None):
    """`python <script> <args>` in the project, left running (a subprocess.Popen's methods; its output
    captured), for a test that signals or kills it."""
    from tests import forkserver
    return forkserver.start([script, *args], cwd=ROOT, env={**os.environ, "MUJOCO_GL": "disable", **(env or {})})


def kill_when(proc, checkpoint: Path, ready, timeout=300, poll=0.05) -> None:
    """SIGKILL proc once its checkpoint satisfies ready(state) (a file caught mid-write is read
    again at the next poll), or at the timeout; the caller checks the run did not finish first."""
    import signal
    import time

    from curriculum.checkpoint import read as read_checkpoint
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            state = read_checkpoint(checkpoint, "test") if checkpoint.exists() else None
        except Exception:
            state = None
        if state and ready(state):
            break
        time.sleep(poll)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def kill_and_roll_back(proc, checkpoint: Path, keep_below: int, kill_at: int, timeout=300) -> bool:
    """SIGKILL proc once a checkpoint at >= kill_at episodes is written, then put back the first
    mid-stage one below keep_below: the resume replays rows a view of the run already holds.
    False when no such early checkpoint was seen."""
    import time

    from curriculum.checkpoint import read as read_checkpoint
    early, deadline = None, time.time() + timeout
    while time.time() < deadline:
        try:
            state, data = read_checkpoint(checkpoint, "test"), checkpoint.read_bytes()
        except Exception:  # not written yet, or caught mid-write: read again at the next poll
            time.sleep(0.02)
            continue
        if early is None and state["mid_stage"] and state["progress"]["episodes"] < keep_below:
            early = data
        if state["progress"]["episodes"] >= kill_at:
            break
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    if early is not None:
        checkpoint.write_bytes(early)
    return early is not None


def killed_and_resumed(args, out: Path, keep_below: int, kill_at: int, env=None):
    """run.py with args into out, SIGKILLed once it checkpoints at >= kill_at episodes and put back
    to its first checkpoint below keep_below (kill_and_roll_back), then resumed: the resume's result."""
    proc = start([*args, f"hydra.run.dir={out}"], env=env)
    caught = kill_and_roll_back(proc, out / "checkpoints" / "last.pt", keep_below=keep_below, kill_at=kill_at)
    assert caught and not (out / "summary.json").exists(), "the run was not caught mid-way"
    return run([f"resume={out}"])
