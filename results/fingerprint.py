"""What this machine computes, and whether it computes what a run's machine did:
python -m results.fingerprint [RUN_DIR] [--threads N] [--torch-threads N] [--json]

Prints this machine's fingerprint (curriculum.fingerprint: MuJoCo's rollouts, the scenarios'
observations and events, each agent's networks; computed afresh, about 4 s) at the given
thread counts, with the kernel environment it was computed under (MKL_CBWR and the like).
With RUN_DIR (a run directory that has provenance.json), the thread counts default to its last
sitting's, and it says what differs from that sitting (commit, libraries, CPU, threads,
environment) and which fingerprint entries differ: equal entries mean a rerun here computes
what the run's machine computed, so its rows match on the same code. Only the entries the run
computes with count (its config's agents, `learning/<agent>.fused` when fused); others that
differ are named aside. A run made in the cross-CPU mode (sim.cross_cpu=true) is compared in
it: MKL_CBWR=COMPATIBLE is set here first, as the run set it. Exit status 0 when those are all
equal (or with no RUN_DIR), 1 when some differ, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from config_error import ConfigError
from curriculum import provenance
from curriculum.kernels import made_cross_cpu, pin as pin_kernels
from curriculum.rerun import components
from curriculum.run_dir import RunDirError


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.fingerprint", description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, nargs="?", metavar="RUN_DIR", help="compare with this run's last sitting")
    p.add_argument("--threads", type=int, help="MuJoCo threads (default: RUN_DIR's, else 1)")
    p.add_argument("--torch-threads", type=int, help="torch threads (default: RUN_DIR's, else 1)")
    p.add_argument("--json", action="store_true", help="print the fingerprint as one JSON object")
    a = p.parse_args(argv)
    source = config = None
    try:
        if a.run is not None:
            if not a.run.is_dir():
                raise RunDirError(f"{a.run}: no such run directory")
            sittings = provenance.read(a.run)
            if not sittings:
                raise RunDirError(f"{a.run} has no provenance.json (made before runs recorded it): "
                                  "nothing to compare with")
            source = sittings[-1]
            config = provenance.run_config(a.run)
            if made_cross_cpu(config):
                pin_kernels(True)  # as the run itself did, before anything here computes
        for name in ("threads", "torch_threads"):
            if getattr(a, name) is not None and getattr(a, name) < 1:
                raise RunDirError(f"--{name.replace('_', '-')} {getattr(a, name)}: must be >= 1")
    except (RunDirError, ConfigError) as e:
        print(f"fingerprint: error: {e}", file=sys.stderr)
        return 2
    threads = (source or {}).get("threads", {})
    mujoco = a.threads or threads.get("mujoco") or 1
    torch_threads = a.torch_threads or threads.get("torch") or 1
    here = provenance.collect(mujoco, torch_threads, cached=False)
    if a.json:
        print(json.dumps(here["fingerprint"], sort_keys=True))
    else:
        print(f"this machine ({here['cpu']['model']}, MuJoCo threads {mujoco}, torch threads {torch_threads}, "
              f"kernel environment {here['environment'] or 'none'}):")
        for key, value in sorted(here["fingerprint"].items()):
            print(f"  {key:18} {value}")
    if source is None:
        return 0
    diffs = provenance.differences(source, here)
    parts, others = provenance.split_parts(provenance.fingerprint_parts(source, here), config)
    aside = (f"; {', '.join(others)} also differ{'s' if len(others) == 1 else ''}, which the run does not "
             "compute with") if others else ""
    print(f"against {a.run}'s last sitting ({source.get('time')}, {source.get('host')}, "
          f"{source.get('cpu', {}).get('model')}): " + ("; ".join(diffs) if diffs else "nothing else differs"))
    if not source.get("fingerprint"):
        print("fingerprint: that sitting records none, so nothing to compare it with")
        return 0
    if not parts:
        unrecorded, _ = provenance.split_parts(provenance.unrecorded_parts(source, here), config)
        shared, _ = provenance.split_parts(set(here["fingerprint"]) & set(source["fingerprint"]), config)
        if unrecorded:
            print(f"fingerprint: the {len(shared)} entries the run's sitting records and computes with are equal, "
                  f"but it predates {', '.join(unrecorded)}: whether {components(unrecorded)} agree is not known "
                  f"from it (a rerun tells){aside}")
        else:
            print(f"fingerprint: all {len(shared)} entries the run computes with are equal: this machine computes "
                  f"what the run's did (on its code, a rerun matches row for row){aside}")
        return 0
    print(f"fingerprint: differs in {', '.join(parts)}: {components(parts)} computes differently here{aside}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
