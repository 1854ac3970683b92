#!/bin/bash
# Continue the full-budget studies (README, "Results: the paper's studies at full budget")
# where the last sitting left them, on this or another machine:
#   results/continue_studies.sh env2_full:paper_env2:agent=ppo env3_full:paper_env3:agent=ppo ...
# Each argument is <published dir under docs/results>:<experiment>[:<override> ...]. First
# every study's published runs (with their checkpoints) are restored into $RUNS/<experiment>;
# then $LANES lanes (default 2, one per core) each run the studies in the given order, one job
# at a time: finished jobs skip, interrupted ones resume, and a job another lane is running is
# left to it (the run directory's lock), so no core idles at a study's end. Every $EVERY
# seconds (default 900), and once at the end, every study is published back with --resumable,
# so what a sitting leaves behind is at most that old; at the end each study's status is printed.
# SIGTERM or Ctrl-C stops it cleanly: each running job checkpoints at its last row, then every
# study is published (exit status 143). RESULTS (default docs/results) is where published studies
# live, RUNS (default runs/studies) where their run directories go, STORE (default: the git ref)
# where unfinished jobs' checkpoints are kept: a directory to commit beside RESULTS where a new
# sitting gets a fresh clone of main and nothing else (launcher.md, "When only main travels").
# An Optuna search is an argument too, <published>:search=<preset>[:<override> ...] (for example
# search_ppo_env3:search=ppo): its trials and storage go to $RUNS/<published>, and the lanes are
# sweepers of one study, a trial each at a time (steady state) until its n_trials are done;
# its trials left running resume from their checkpoints, and the lanes go on to the next argument.
set -u
RESULTS=${RESULTS:-docs/results}
RUNS=${RUNS:-runs/studies}
EVERY=${EVERY:-900}
LANES=${LANES:-2}
PY=${PY:-.venv/bin/python}
STORE_ARGS=(${STORE:+--store "$STORE"})
RUN_PY=$(dirname "$0")/../run.py
export MUJOCO_GL=${MUJOCO_GL:-disable}

runs_dir() {  # <published> <experiment or search=preset>: where its run directories go
    case "$2" in *=*) echo "$RUNS/$1" ;; *) echo "$RUNS/$2" ;; esac
}

selector() {  # a study's experiment, or a search's preset as given (search=ppo)
    case "$1" in *=*) echo "$1" ;; *) echo "+experiment=$1" ;; esac
}

studies() {  # "<published> <runs dir>", once per study though several arguments run parts of one
    local -A seen=()
    for spec in "$@"; do
        IFS=: read -r name study _ <<< "$spec"
        local dir=$(runs_dir "$name" "$study")
        [ -n "${seen[$dir]:-}" ] || { seen[$dir]=1; echo "$name $dir"; }
    done
}

publish_all() {
    studies "$@" | while read -r name dir; do
        [ ! -d "$dir" ] || $PY -m results.publish "$dir" "$RESULTS/$name" --resumable "${STORE_ARGS[@]}" < /dev/null
    done
}

lane() {
    for spec in "$@"; do
        IFS=: read -r name study overrides <<< "$spec"
        $PY "$RUN_PY" -m "$(selector "$study")" ${overrides//:/ } hydra.sweep.dir="$(runs_dir "$name" "$study")" \
            sim.nthread=1 progress=false || return
    done
}

studies "$@" | while read -r name dir; do
    [ ! -d "$RESULTS/$name" ] || $PY -m results.restore "$RESULTS/$name" "$dir" "${STORE_ARGS[@]}" < /dev/null
done
stop_publisher() {
    kill -STOP $publisher 2> /dev/null; pkill -P $publisher; kill -KILL $publisher 2> /dev/null  # and its sleep, which holds stdout
}

stop_all() {  # SIGTERM or Ctrl-C: no lane starts another job, every running job checkpoints at its
    # last row and ends (README, "Stopping"), and then what they left is published, as at the end
    # Only this script's own jobs: the lanes' children (another program's run.py in the same
    # process group, a test runner's other worker, is left alone)
    trap '' TERM INT
    local jobs=() lane job
    for lane in "${lanes[@]}"; do jobs+=($(pgrep -P "$lane" -f 'run\.py')); done
    kill -TERM "${lanes[@]}" "${jobs[@]}" 2> /dev/null
    for job in "${jobs[@]}"; do
        while kill -0 "$job" 2> /dev/null; do sleep 1; done
    done
    stop_publisher
    publish_all "$@"
    echo "continue_studies.sh: stopped; the same command continues every study"
    exit 143
}

(while sleep "$EVERY"; do publish_all "$@"; done) &
publisher=$!
disown $publisher  # it is killed at the end; no "Killed" line from bash's job table
lanes=()
for _ in $(seq "$LANES"); do
    lane "$@" &
    lanes+=($!)
done
trap 'stop_all "$@"' TERM INT
status=0
for pid in "${lanes[@]}"; do
    wait "$pid" || status=1
done
stop_publisher
publish_all "$@"
for spec in "$@"; do  # where every study and search stands now (python -m results.status)
    IFS=: read -r name study overrides <<< "$spec"
    $PY -m results.status "$(selector "$study")" ${overrides//:/ } hydra.sweep.dir="$(runs_dir "$name" "$study")" < /dev/null
done
exit $status
