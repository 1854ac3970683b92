#!/bin/bash
# Continue the full-budget studies (README, "Results: the paper's studies at full budget")
# where the last sitting left them, on this or another machine:
#   results/continue_studies.sh env2_full:paper_env2:agent=ppo env3_full:paper_env3:agent=ppo ...
# Each argument is <published dir under docs/results>:<experiment>[:<override> ...]. For each in
# turn: restore its published runs (with their checkpoints) into $RUNS/<experiment>, run
# the study (finished jobs skip, interrupted ones resume), publish it back with --resumable;
# while it runs, publish every $EVERY seconds (default 900), so what a sitting leaves behind is
# at most that old. RESULTS (default docs/results) is where published studies live, RUNS
# (default runs/studies) where their run directories go.
set -u
RESULTS=${RESULTS:-docs/results}
RUNS=${RUNS:-runs/studies}
EVERY=${EVERY:-900}
PY=${PY:-.venv/bin/python}
export MUJOCO_GL=${MUJOCO_GL:-disable}
for spec in "$@"; do
    IFS=: read -r name study overrides <<< "$spec"
    runs=$RUNS/$study
    [ -d "$RESULTS/$name" ] && $PY -m results.restore "$RESULTS/$name" "$runs"
    (while sleep "$EVERY"; do $PY -m results.publish "$runs" "$RESULTS/$name" --resumable; done) &
    publisher=$!
    $PY "$(dirname "$0")/../run.py" -m +experiment="$study" ${overrides//:/ } hydra.sweep.dir="$runs" \
        hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1 progress=false
    status=$?
    kill -STOP $publisher; pkill -P $publisher; kill -KILL $publisher  # with its sleep, which holds stdout
    $PY -m results.publish "$runs" "$RESULTS/$name" --resumable
    [ $status -eq 0 ] || exit $status
done
