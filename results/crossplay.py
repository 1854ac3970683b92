"""Cross-play: every finished run's attackers against every defender policy, one matrix.

    python -m results.crossplay --attackers runs/studies/selfplay_env3 --defenders runs/studies/selfplay_env3 \
        still chase@0.5 keeper+chase@1 --episodes 32 --baseline cones_only --out docs/results/selfplay_env3/crossplay

Rows are the attacker runs' conditions (as compare.py labels them; the runs under each
--attackers directory, searched recursively), and any scripted attacker given among them
(`relay`, `relay@0.5`: opponents/attackers.py), which plays every attacker run's final task
from that run's episode starts, so its row reads the defenders against an attacker that never
learned, over the same starts and as many runs. Columns are defender groups: a directory's
finished self-play runs (opponent=learn; their away learner's last weights; its other runs left
out, with a line saying so), grouped by condition, or a scripted setting written as `name`,
`name@speed` or `a+b@speed` (`still`, `chase@0.5`, `keeper+chase@1`, the labels eval.csv's panel
columns use). Every attacker run plays
--episodes fresh episodes against every member of every group on its own final task with that
group's defenders, with its evaluation's action rule (`eval.greedy`); the defenders act alike.
Episode starts depend on the attacker run's seed and --seed only, so every column plays the same
starts. A cell is the attackers' success: per attacker run, the mean over the group's members
(a self-play run's own defenders, trained with its attackers, left out and reported apart),
then the mean over the row's runs with a 95% bootstrap CI over them (seeds); the `mean` column
is each run's mean over the groups, so a row's one figure of how many opponents it beats.
--baseline ROW (a row's label, or a text only it contains) adds each other row's difference
from it, per column and in the mean: a 95% bootstrap CI over the two rows' runs and a two-sided
permutation test's p (unpaired, as compare.py without --paired).

Printed as Markdown; with --out DIR also crossplay.md, crossplay.csv (one row per cell),
crossplay_pairs.csv (one row per attacker run and defender member, written as each pair ends, with
the CPU that played it) and
crossplay.png (a heat map, the mean column last). A study's matrix is long (an hour or more, estimated), so --resume
continues one that stopped: the pairs DIR's crossplay_pairs.csv holds for the same --episodes and
--seed are read back, not played again (every run is finished, so a pair's result does not change),
and --jobs N plays pairs in N processes side by side (one per core: --jobs 2 on two cores); every
pair plays at one torch thread, so its result is the same whatever --jobs.
Every run needs its checkpoints/last.pt (a published copy has none: use the study's own run
directories, or restore a study published with --resumable, whose store keeps finished runs' policies).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders

import numpy as np  # noqa: E402

from results import CompareError  # noqa: E402
from results.load import find_runs, label_conditions, write_csv  # noqa: E402
from results.stats import bootstrap_ci  # noqa: E402
from results.table import match_condition  # noqa: E402

CELL_COLUMNS = ["attackers", "defenders", "success", "ci_low", "ci_high", "attacker_runs", "defender_members", "episodes",
                "baseline", "diff", "diff_ci_low", "diff_ci_high", "diff_p"]
MEAN = "mean"  # the column of each run's mean over the defender groups
PAIR_COLUMNS = ["attackers", "attacker_run", "seed", "defenders", "defender", "episodes", "crossplay_seed",
                "success_rate", "cpu"]


def cpu_kind() -> str:
    """The CPU a pair is played on, as `model (torch's kernel capability)`: outside the cross-CPU
    mode a policy's forward pass, so a pair's result, can differ in its last bits between kinds."""
    from curriculum.provenance import cpu
    here = cpu()
    return f"{here['model']} ({here['torch_capability']})"


def played_pairs(path: Path, episodes: int, seed: int) -> dict:
    """(attacker_run, defender) -> the row of each pair an earlier crossplay wrote to path with
    these --episodes and --seed (--resume); a line a stop cut short is left out."""
    if not path.exists():
        return {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != PAIR_COLUMNS:
            raise CompareError(f"{path}: its columns are not crossplay's ({', '.join(PAIR_COLUMNS)}); "
                               "give another --out, or leave out --resume")
        out = {}
        for r in reader:
            try:
                if r["episodes"] == str(episodes) and r["crossplay_seed"] == str(seed):
                    out[r["attacker_run"], r["defender"]] = {**r, "success_rate": float(r["success_rate"])}
            except (TypeError, ValueError):  # a half-written last line
                pass
        return out


def pairs_csv(pairs: list) -> bytes:
    """crossplay_pairs.csv's text for these rows."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=PAIR_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(pairs)
    return out.getvalue().encode()


def at_speed(text: str, flag: str):
    """`name@speed` as (name, speed), speed None when not given; ConfigError for a speed not a number."""
    from config_error import ConfigError
    name, _, speed = text.partition("@")
    try:
        return name, float(speed) if speed else None
    except ValueError:
        raise ConfigError(f"{flag} {text}: the speed after @ must be a number in [0, 1]") from None


def scripted(text: str) -> dict:
    """`a+b@speed` as env keys: {'opponents': ..., 'opponent_speed': ...}."""
    names, speed = at_speed(text, "--defenders")
    parts = names.split("+")
    return {"opponents": parts[0] if len(parts) == 1 else parts, "opponent_speed": 1.0 if speed is None else speed}


def defender_groups(entries) -> dict:
    """group name -> members, each ("scripted", env keys) or ("learned", run path)."""
    from curriculum.evaluation import NO_LEARNED, saved_run_config, learned_defenders
    from opponents import OPPONENTS
    groups = {}
    for entry in entries:
        if Path(entry).is_dir():
            runs = [r for r in find_runs([entry]) if r.status == "finished"]
            if not runs:
                raise CompareError(f"--defenders {entry}: no finished runs in it")
            learned = [r for r in runs if learned_defenders(saved_run_config(r.path))]
            if not learned:  # a run given by itself, or a study of none
                why = NO_LEARNED if len(runs) == 1 else "none of its finished runs has learned defenders"
                raise CompareError(f"--defenders {entry}: {why}")
            if len(learned) < len(runs):  # a study's other conditions (against cones, scripted): attackers only
                print(f"--defenders {entry}: {len(runs) - len(learned)} of its {len(runs)} finished runs have no "
                      f"learned defenders and are left out", file=sys.stderr)
            runs = learned
            label_conditions(runs)
            for r in runs:
                name = Path(entry).name if r.condition == "all runs" else r.condition
                groups.setdefault(name, []).append(("learned", r.path))
        else:
            keys = scripted(entry)
            names = keys["opponents"] if isinstance(keys["opponents"], list) else [keys["opponents"]]
            unknown = [n for n in names if n not in OPPONENTS or n == "learn"]
            if unknown:
                raise CompareError(f"--defenders {entry}: {unknown[0]!r} is neither a directory nor a scripted opponent "
                                   f"(allowed: {', '.join(n for n in OPPONENTS if n != 'learn')})")
            groups[entry] = [("scripted", keys)]
    return groups


def attacker_entries(entries) -> tuple:
    """(directories, [(row, label, config -> policy)]): `relay` or `relay@0.5` is a scripted attacker
    (opponents/attackers.py), played on each attacker run's final task and starts."""
    from envs import layout
    from opponents.attackers import ATTACKERS, scripted_attackers
    dirs, rows = [], []
    for entry in entries:
        if Path(entry).is_dir():
            dirs.append(entry)
            continue
        name, speed = at_speed(entry, "--attackers")
        if name not in ATTACKERS:
            raise CompareError(f"--attackers {entry}: neither a directory nor a scripted attacker "
                               f"(registered: {', '.join(ATTACKERS)})")
        options = {"name": name, **({} if speed is None else {"speed": speed})}
        label = scripted_attackers(options, {}, f"--attackers {entry}")[0]  # checks the options
        rows.append((f"{label} (scripted)", label, lambda cfg, o=options, e=entry: scripted_attackers(
            o, layout.slices(cfg.env.max_defenders, cfg.env.history_obs), f"--attackers {e}")[1]))
    return dirs, rows


def play(attacker_run: Path, attackers: tuple, member, episodes: int, seed: int, defenders_cache: dict) -> float:
    """The attackers of attacker_run (its config and agent, from saved_policy) against one
    defender member: their success rate."""
    from config_error import ConfigError
    from curriculum.evaluation import final_task, play_episodes, saved_defenders
    from opponents import resolve

    cfg, agent = attackers
    env = final_task(cfg).env
    kind, what = member
    away = None
    if kind == "scripted":
        count = len(what["opponents"]) if isinstance(what["opponents"], list) else max(env.defenders, 1)
        env = dataclasses.replace(env, defenders=count, **what)
        resolve(env.opponents, env.opponent_speed, env.defenders, env.max_defenders, f"--defenders {what}")
    else:
        if what not in defenders_cache:
            defenders_cache[what] = saved_defenders(what)
        d_cfg, count, away = defenders_cache[what]
        if d_cfg.env.history_obs != env.history_obs or count > env.max_defenders:
            raise ConfigError(f"{what}'s defenders ({count}, history_obs {d_cfg.env.history_obs}) cannot play "
                              f"{attacker_run}'s final task (max_defenders {env.max_defenders}, history_obs {env.history_obs})")
        env = dataclasses.replace(env, defenders=count, opponents="learn")
    success = play_episodes(agent, env, cfg.sim, episodes, 30_000_001 + seed * 1000 + cfg.seed, cfg.eval.greedy,
                            np.random.default_rng([cfg.seed, seed, 31]), away=away)[0]
    return float(success.mean())


_PLAYERS = []  # what a forked worker reads: the players, set before its pool starts
_DEFENDERS = {}  # each process's learned defenders, loaded once


def _play_one(task) -> tuple:
    k, i, member, episodes, seed = task
    _, _, r, cfg, agent = _PLAYERS[i]
    return k, play(r.path, (cfg, agent), member, episodes, seed, _DEFENDERS)


def played(todo: list, players: list, episodes: int, seed: int, jobs: int):
    """(index into pairs, success rate) for each pair of todo as it ends, played in `jobs`
    processes forked from this one (each pair's result is the same in any of them: every pair
    plays at one torch thread, its episode starts fixed by its attacker run and seed)."""
    _PLAYERS[:] = players
    tasks = [(k, i, member, episodes, seed) for k, i, member in todo]
    if jobs == 1 or len(tasks) < 2:
        yield from map(_play_one, tasks)
        return
    import multiprocessing
    with multiprocessing.get_context("fork").Pool(min(jobs, len(tasks))) as pool:
        yield from pool.imap_unordered(_play_one, tasks)


def own_pairs(pairs: list, groups: dict) -> list:
    """The pairs of a self-play run's attackers against its own defenders: trained together, so
    they say how the two met in training, not how the attackers fare against strangers."""
    learned = {str(m[1]) for members in groups.values() for m in members if m[0] == "learned"}
    return [q for q in pairs if q["defender"] in learned and Path(q["defender"]).resolve() == Path(q["attacker_run"]).resolve()]


def matrix(pairs: list, rows: list, groups: dict, episodes: int, baseline: str = None) -> list:
    """The cells (row, column) of the pairs (a run's own left out by the caller: own_pairs): per
    attacker run the mean over the column's members (for MEAN, over the columns), then the mean over
    the row's runs with a bootstrap CI; with a baseline row, each other row's difference from it in
    every column."""
    from results.stats import difference_ci, permutation_p
    per_run = {}  # (row, column) -> that row's runs' success against the column
    for a in rows:
        runs = {run: {} for run in dict.fromkeys(q["attacker_run"] for q in pairs if q["attackers"] == a)}
        for run, by_group in runs.items():
            for d in groups:  # a run whose only member of a group is its own has no value there
                mine = [q["success_rate"] for q in pairs if q["attacker_run"] == run and q["defenders"] == d]
                if mine:
                    by_group[d] = float(np.mean(mine))
        for d in groups:
            per_run[a, d] = [g[d] for g in runs.values() if d in g]
        per_run[a, MEAN] = [float(np.mean(list(g.values()))) for g in runs.values()]
    cells = []
    for a in rows:
        for d in [*groups, MEAN]:
            x = per_run[a, d]
            lo, hi = bootstrap_ci(x) if x else (np.nan, np.nan)  # none: every member was a run's own
            cell = {"attackers": a, "defenders": d, "success": float(np.mean(x)) if x else np.nan, "ci_low": lo, "ci_high": hi,
                    "attacker_runs": len(x), "defender_members": sum(map(len, groups.values())) if d == MEAN
                    else len(groups[d]), "episodes": episodes, "baseline": baseline or ""}
            if baseline and a != baseline and x and per_run[baseline, d]:
                diff, dlo, dhi = difference_ci(x, per_run[baseline, d])
                cell |= {"diff": diff, "diff_ci_low": dlo, "diff_ci_high": dhi, "diff_p": permutation_p(x, per_run[baseline, d])}
            cells.append(cell)
    return cells


def markdown(cells: list, rows: list, cols: list, episodes: int, baseline: str = None, own: list = (),
             fixed: list = ()) -> str:
    cell = {(c["attackers"], c["defenders"]): c for c in cells}
    head = f"| attackers | runs | {' | '.join(cols)} | {MEAN} |\n|---|---|{'---|' * (len(cols) + 1)}\n"
    line = lambda a, show: f"| {a} | {cell[a, MEAN]['attacker_runs']} | {' | '.join(show(cell[a, d]) for d in [*cols, MEAN])} |\n"
    text = ("Attackers' success (rows) against each defender group (columns): mean over the row's runs "
            f"[95% bootstrap CI over them], {episodes} episodes per run and member; {MEAN}: each run's mean "
            "over the groups.\n\n" + head)
    text += "".join(line(a, lambda c: f"{c['success']:.3f} [{c['ci_low']:.2f}, {c['ci_high']:.2f}]") for a in rows)
    if fixed:  # a scripted attacker is one policy: its "runs" are the attacker runs' starts, not seeds
        text += (f"\nScripted attackers ({', '.join(f'`{a}`' for a in fixed)}): each a fixed policy played from "
                 "every attacker run's episode starts, so a row's runs are those starts, and its CI (and a p "
                 "against it) measure how the starts spread, not how seeds do.\n")
    if own:
        text += (f"\nLeft out of the cells: the {len(own)} pairs of a self-play run's attackers against its own "
                 f"defenders, trained together (their mean success {np.mean([q['success_rate'] for q in own]):.3f}).\n")
    if baseline:
        text += (f"\nDifferences from the attackers `{baseline}`: difference of the means [95% bootstrap CI over "
                 "the two rows' runs], two-sided permutation p.\n\n" + head)
        text += "".join(line(a, lambda c: f"{c['diff']:+.3f} [{c['diff_ci_low']:+.2f}, {c['diff_ci_high']:+.2f}], "
                                          f"p {c['diff_p']:.3f}") for a in rows if a != baseline)
    return text


def heat_map(cells: list, rows: list, cols: list, path: Path) -> None:
    """The matrix with its `mean` column last, set apart by a line (the column a verdict reads)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = [*cols, MEAN]
    grid = np.array([[next(c["success"] for c in cells if c["attackers"] == r and c["defenders"] == d)
                      for d in cols] for r in rows])
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(cols), 1.2 + 0.6 * len(rows)))
    im = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis")
    for i in range(len(rows)):
        for j in range(len(cols)):
            ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", color="w" if grid[i, j] < 0.6 else "k")
    ax.axvline(len(cols) - 1.5, color="w", lw=3)
    ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right")
    ax.set_yticks(range(len(rows)), rows)
    ax.set_xlabel("defenders")
    ax.set_ylabel("attackers")
    fig.colorbar(im, ax=ax, label="attackers' success")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.crossplay", description=__doc__.splitlines()[0])
    p.add_argument("--attackers", nargs="+", required=True, help="run or study directories (searched recursively)")
    p.add_argument("--defenders", nargs="+", required=True,
                   help="directories of self-play runs, or scripted settings: still, chase@0.5, keeper+chase@1")
    p.add_argument("--episodes", type=int, default=32, help="episodes per attacker run and defender member (32)")
    p.add_argument("--seed", type=int, default=0, help="changes every run's episode starts (0)")
    p.add_argument("--out", type=Path, help="a directory for crossplay.md, .csv, _pairs.csv and .png")
    p.add_argument("--resume", action="store_true",
                   help="read back the pairs --out's crossplay_pairs.csv holds for these --episodes and --seed")
    p.add_argument("--jobs", type=int, default=1, help="processes playing pairs side by side, one per core (1)")
    p.add_argument("--baseline", help="a row (its label, or a text only it contains): each other row's difference from it")
    args = p.parse_args(argv)
    from config_error import ConfigError
    import torch
    from curriculum.evaluation import saved_policy
    from curriculum.kernels import pin_for_runs
    from curriculum.provenance import run_config
    from curriculum.run_dir import RunDirError, write_atomic
    try:
        if args.episodes < 1:
            raise ConfigError(f"--episodes {args.episodes}: must be >= 1")
        if args.jobs < 1:
            raise ConfigError(f"--jobs {args.jobs}: must be >= 1 (processes playing pairs side by side)")
        if args.resume and not args.out:
            raise ConfigError("--resume continues the crossplay_pairs.csv of an --out directory: give --out")
        log = args.out / "crossplay_pairs.csv" if args.out else None
        done = played_pairs(log, args.episodes, args.seed) if args.resume else {}
        dirs, scripted_rows = attacker_entries(args.attackers)
        runs = [r for r in find_runs(dirs) if r.status == "finished"] if dirs else []
        if not runs:
            raise CompareError(f"no finished runs in {', '.join(dirs)}" if dirs else
                               "--attackers: a scripted attacker plays the final tasks of attacker runs; "
                               "give at least one run or study directory beside it")
        label_conditions(runs)
        torch.set_num_threads(1)  # a pair's result the same whatever --jobs (and fork-safe)
        runs.sort(key=lambda r: (r.condition, r.config.get("seed")))
        groups = defender_groups(args.defenders)
        learned = [member[1] for members in groups.values() for member in members if member[0] == "learned"]
        pin_for_runs([r.config for r in runs] + [run_config(path) for path in learned])
        pairs, players, reused, here = [], [], 0, cpu_kind()
        for r in runs:  # players (row, id, run, config, policy): each run's attackers, then the scripted ones
            cfg, _, agent = saved_policy(r.path, defenders=0, opponents="still")  # once per attacker run
            players.append((r.condition, str(r.path), r, cfg, agent))
        players += [(row, f"{label} on {r.path}", r, cfg, make(cfg)) for row, label, make in scripted_rows
                    for _, _, r, cfg, _ in list(players)]
        rows = list(dict.fromkeys(row for row, *_ in players))
        baseline = match_condition(rows, args.baseline, "attacker rows") if args.baseline else None
        if log:  # the pairs read back, then each pair as it ends: a stopped matrix continues with --resume
            write_atomic(log, pairs_csv(list(done.values())))
            f = open(log, "a", newline="")
            writer = csv.DictWriter(f, fieldnames=PAIR_COLUMNS)
        todo, labels = [], {}  # (index into pairs, player, member): the pairs to play, in the matrix's order
        for i, (row, who, r, cfg, agent) in enumerate(players):
            for name, members in groups.items():
                for member in members:
                    defender = str(member[1]) if member[0] == "learned" else name
                    pair = {"attackers": row, "attacker_run": who, "seed": r.config.get("seed"), "defenders": name,
                            "defender": defender, "episodes": args.episodes, "crossplay_seed": args.seed}
                    if (who, defender) in done:
                        pairs.append({**pair, **{k: done[who, defender][k] for k in ("success_rate", "cpu")}})
                        reused += 1
                    else:
                        pairs.append(pair)
                        todo.append((len(pairs) - 1, i, member))
                        labels[len(pairs) - 1] = (f"{who if row != r.condition else r.path.name} vs "
                                                  f"{member[1].name if member[0] == 'learned' else name}")
        for k, rate in played(todo, players, args.episodes, args.seed, args.jobs):  # as each pair ends
            q = pairs[k] | {"success_rate": rate, "cpu": here}
            pairs[k] = q
            if log:
                writer.writerow(q)
                f.flush()
            print(f"{labels[k]}: {rate:.3f}", file=sys.stderr)
        if args.resume:
            elsewhere = sorted({q["cpu"] for q in pairs} - {here})  # of the pairs read back: played ones are here
            print(f"crossplay: {reused} of {len(pairs)} pairs read back from {log}"
                  + (f"; some played on another CPU kind ({', '.join(elsewhere)}), this one is {here}" if elsewhere else ""),
                  file=sys.stderr)
    except (CompareError, ConfigError, RunDirError) as e:
        print(f"crossplay: error: {e}", file=sys.stderr)
        return 2
    own = own_pairs(pairs, groups)
    cells = matrix([q for q in pairs if q not in own], rows, groups, args.episodes, baseline)
    text = markdown(cells, rows, list(groups), args.episodes, baseline, own,
                    [row for row, _, _ in scripted_rows])
    print(text, end="")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "crossplay.md").write_text(text)
        write_csv(args.out / "crossplay.csv", CELL_COLUMNS, cells)
        f.close()
        write_atomic(log, pairs_csv(pairs))  # in the matrix's order
        heat_map(cells, rows, list(groups), args.out / "crossplay.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
