"""stepwise's entry point: python run.py [group=option ...] [key=value ...]

Composes conf/config.yaml with Hydra, validates it, runs the curriculum and
returns the run's objective (a float) for sweepers. `resume=<run dir>`
continues a stopped run from its last checkpoint, with the config saved in
that directory (other overrides are ignored); `rerun=<run dir> [key=value ...]` runs
a run again from its saved config into a new directory (curriculum/rerun.py).
"""
from __future__ import annotations

import logging
import os
import signal
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from hydra.types import RunMode  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from curriculum.experiment import ExperimentConfig, register_schema, saved_config, validate  # noqa: E402
from curriculum.orchestrator import Orchestrator, TrainingError  # noqa: E402
from curriculum import provenance  # noqa: E402
from curriculum.kernels import pin as pin_kernels  # noqa: E402
from curriculum.rerun import after as explain_after, before as explain_before  # noqa: E402
from curriculum.rerun import check_unused, fresh_dir, prepare, rerun_config  # noqa: E402
from curriculum.restart import previous  # noqa: E402
from curriculum.checkpoint import layout_of, load as load_checkpoint  # noqa: E402
from curriculum.run_dir import RunDirBusy, RunDirError, claimed, write_job_files  # noqa: E402
from curriculum.stages import check_stage_keys  # noqa: E402
from config_error import ConfigError  # noqa: E402

register_schema()
log = logging.getLogger("stepwise")


def fail(message: str) -> None:
    print(f"stepwise: error: {message}", file=sys.stderr)
    sys.exit(2)


def train(cfg: ExperimentConfig, run_dir: Path, checkpoint=None, report=None) -> dict:
    """Run (or, from a loaded checkpoint, continue) one experiment in run_dir; return its summary."""
    pin_kernels(validate(cfg).sim.cross_cpu)
    return Orchestrator(cfg, run_dir, checkpoint=checkpoint, report=report).run()


def resume_run(run_dir: str) -> float:
    path = Path(run_dir)
    load_checkpoint(path)  # fails first, and clearly, on a missing dir or a bad checkpoint
    cfg = saved_config(path, f"resume={run_dir}")
    layout = layout_of(cfg.env.max_defenders, cfg.env.history_obs)
    load_checkpoint(path, layout)  # written for this run's observations, before the lock is taken
    with claimed(path):
        checkpoint = load_checkpoint(path, layout)  # the holder may have written a newer one meanwhile
        # a sweep's trial was told its end by the sweeper, so a resumed run reports to nobody
        return float(train(cfg, path, checkpoint=checkpoint)["objective"])


def rerun(source: str, overrides) -> float:
    cfg, out = rerun_config(source, overrides)
    pin_kernels(validate(cfg).sim.cross_cpu)  # before the fingerprint below computes
    if out is None:
        out = fresh_dir()
    out.mkdir(parents=True, exist_ok=True)
    here = provenance.collect(cfg.sim.nthread, cfg.sim.torch_threads)
    with claimed(out):  # two reruns given one hydra.run.dir: the second stops before writing
        check_unused(out)  # checked again: another rerun may have got there first
        prepare(cfg, out, source, overrides)
        for line in [f"stepwise: rerunning {source} into {out}", *explain_before(Path(source), here)]:
            print(line, file=sys.stderr)
        objective = float(train(cfg, out)["objective"])
    for line in explain_after(Path(source), out):
        print(line, file=sys.stderr)
    return objective


def sweep_job(cfg: ExperimentConfig, run_dir: Path, files: dict) -> float:
    """One run, linked to its Optuna trial when a sweeper set trial.number. A run directory
    that already holds this run is continued: finished -> skipped, interrupted -> resumed;
    one that another process is running in raises RunDirBusy. `files` (.hydra/'s) are
    written only by a job that runs."""
    validate(cfg)
    with claimed(run_dir):
        return _job(cfg, run_dir, files)


def _job(cfg: ExperimentConfig, run_dir: Path, files: dict) -> float:
    kind, found = previous(run_dir, cfg)
    if kind == "skip":
        log.info("%s already %s: skipped (objective %s)", run_dir, found["status"], found["objective"])
        if cfg.trial.number is not None and found["status"] != "finished":  # a trial run again after its
            # sweeper died before telling its end (sweeps/shared_study.py adopt_orphans): tell the same end
            from optuna import TrialPruned
            raise (TrialPruned if found["status"] == "pruned" else TrainingError)(found.get("reason", found["status"]))
        return float(found["objective"])
    write_job_files(run_dir, files)
    checkpoint = found if kind == "resume" else None
    if kind == "resume":
        log.info("%s: resuming from its checkpoint at episode %d", run_dir, found["progress"]["episodes"])
    if cfg.trial.number is None:
        return float(train(cfg, run_dir, checkpoint=checkpoint)["objective"])
    from optuna import TrialPruned
    from sweeps.trial_link import TrialLink
    summary = train(cfg, run_dir, checkpoint=checkpoint, report=TrialLink(cfg.trial, run_dir).report)
    if summary["status"] == "pruned":
        raise TrialPruned(summary["reason"])  # the sweeper marks the trial pruned
    return float(summary["objective"])


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg) -> float:
    hydra_cfg = HydraConfig.get()
    files = {"config.yaml": OmegaConf.to_yaml(cfg), "hydra.yaml": OmegaConf.to_yaml(HydraConfig.instance().cfg),
             "overrides.yaml": OmegaConf.to_yaml(hydra_cfg.overrides.task)}  # as Hydra writes them
    logging.getLogger("absl").setLevel(logging.WARNING)  # dm_control's start-up INFO lines
    try:
        check_stage_keys(cfg.curriculum.stages)
        return sweep_job(OmegaConf.to_object(cfg), Path(hydra_cfg.runtime.output_dir), files)
    except RunDirBusy as e:
        if hydra_cfg.mode != RunMode.MULTIRUN:
            fail(str(e))
        log.warning("job %s skipped: %s", hydra_cfg.job.num, e)  # another lane of the study has it
        return float("nan")
    except (ConfigError, RunDirError, TrainingError) as e:
        if hydra_cfg.mode == RunMode.MULTIRUN:  # the job fails, its sweep decides what happens next
            print(f"stepwise: error: job {hydra_cfg.job.num}: {e}", file=sys.stderr)
            raise type(e)(str(e)) from None  # Hydra shows this short trace, not the whole stack
        fail(str(e))


def _descendants(pid: int) -> list:
    """Every live process below pid (Linux /proc): a joblib study's workers and their helpers."""
    children = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def _stop_with_workers(signum, frame) -> None:
    """SIGTERM/SIGINT to `run.py -m`: stop its launcher's workers too (joblib's loky workers
    outlive their parent and would go on writing into the sweep directory), then die of it."""
    for pid in _descendants(os.getpid()):
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _arg(argv, key):
    for arg in argv[1:]:
        if arg.startswith(f"{key}=") and arg != f"{key}=null":
            return arg.split("=", 1)[1]
    return None


def _check_output_subdir(argv) -> None:
    """Hydra's own .hydra/ writing comes before a job can see its directory's lock or find its
    run finished (conf/config.yaml turns it off; run.py writes the files): not to be turned on."""
    for arg in argv[1:]:
        key, sep, value = arg.partition("=")
        if sep and key.lstrip("+~") == "hydra.output_subdir" and value != "null":
            fail(f"{arg}: run.py writes .hydra/ itself, once a job holds its run directory (Hydra's "
                 "writing comes first and would overwrite a finished run's); allowed: hydra.output_subdir=null")


if __name__ == "__main__":
    target, source = _arg(sys.argv, "resume"), _arg(sys.argv, "rerun")
    if target or source:  # before Hydra, so nothing is created or overwritten in a run directory
        try:
            if target:
                print(resume_run(target))
            else:
                print(rerun(source, [a for a in sys.argv[1:] if not a.startswith("rerun=")]))
        except (ConfigError, RunDirError, TrainingError) as e:
            fail(str(e))
    else:
        _check_output_subdir(sys.argv)
        if "-m" in sys.argv[1:] or "--multirun" in sys.argv[1:]:
            for sig in (signal.SIGTERM, signal.SIGINT):
                signal.signal(sig, _stop_with_workers)
        try:
            main()
        except KeyboardInterrupt:  # Ctrl-C: a running run said where it stopped; no traceback
            sys.exit(130)
