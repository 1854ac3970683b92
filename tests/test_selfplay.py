"""opponent=learn: the defenders as a second learner, from observations of their own (mirrored:
the away team attacks -x), paid minus the attackers' extrinsic reward, on a declared schedule."""
import csv

import numpy as np
import pytest
import torch

from envs import layout
from envs.batch_backend import BatchVecEnv
from envs.composer_backend import ComposerVecEnv
from curriculum.away import AwayReward, AwayTeam, OpponentConfig
from curriculum.pool import Pool, pfsp
from curriculum.ratings import Elo
from rewards import Reward, RewardConfig, TaskRewards
from tests.cli import FEW_EPOCHS, kill_when, run, start
from tests.scripted import FORWARD
from tests.test_batch_parity import busy_env3

SELFPLAY = ["env=env4", "opponent=learn", "agent=ppo", "agent.rollout_steps=6", *FEW_EPOCHS,
            "curriculum=single", "curriculum.stages.train.episodes=24", "env.time_limit=1.0", "sim.num_envs=4",
            "eval.every=8", "eval.episodes=2", "checkpoint_every=4", "progress=false"]


# alternate with snapshots: every update joins the pool, the frozen team plays a snapshot 70% of the time
POOLED = [*SELFPLAY, "curriculum.stages.train.episodes=40", "opponent.schedule=alternate", "opponent.team_change=8",
          "opponent.latest_ratio=0.3", "opponent.snapshot_every=1", "opponent.window=3", "opponent.sampler=pfsp"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """Finished runs the anchor, cross-play and saved-defender tests read: two self-play seeds
    (sp/0, sp/1) and one run against cones (still), 8 episodes each, once per test process."""
    root = tmp_path_factory.mktemp("finished")
    res = run(["-m", *SELFPLAY, "curriculum.stages.train.episodes=8", "seed=0,1", f"hydra.sweep.dir={root / 'sp'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    # anchors declared where no defender learns (a study's cones condition): checked, not played
    res = run([*SELFPLAY, "env.opponents=still", "curriculum.stages.train.episodes=8", "opponent.anchors=[{scripted:relay}]",
               f"hydra.run.dir={root / 'still'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (root / "still.stderr").write_text(res.stderr)
    return root


def rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in csv.DictReader(f)]


@pytest.mark.parametrize("defenders", [1, 2])
def test_the_defenders_observations_match_on_both_backends_across_resets(defenders):
    cfg = busy_env3(defenders, opponents="learn")
    c, b = ComposerVecEnv(cfg, 2, 3), BatchVecEnv(cfg, 2, 3, nthread=1)
    b.reset(), c.reset()
    np.testing.assert_allclose(b.away_obs, c.away_obs, atol=1e-9)
    rng, dones = np.random.default_rng(defenders), 0
    for t in range(120):
        a, away = rng.uniform(-1, 1, (2, 2, 3)), rng.uniform(-1, 1, (2, defenders, 3))
        oc, ec, _ = c.step(a, away)
        ob, eb, _ = b.step(a, away)
        np.testing.assert_allclose(ob, oc, atol=1e-7, err_msg=f"attackers, step {t}")
        np.testing.assert_allclose(b.away_final_obs, c.away_final_obs, atol=1e-7, err_msg=f"defenders' final, step {t}")
        np.testing.assert_allclose(b.away_obs, c.away_obs, atol=1e-7, err_msg=f"defenders, step {t}")
        dones += int(ec.done.sum())
    assert dones >= 4 and b.away_obs.shape == (2, defenders, layout.obs_dim(0, True, away=True))


def alternating(n):
    """draw_tasks for n environments: each plays its tasks 0 and 1 in turn (env 1 starts with 1)."""
    count = np.arange(n)
    def draw(ids):
        k = count[ids] % 2
        count[ids] += 1
        return k
    return draw


def test_a_mixture_of_learned_and_scripted_defenders_matches_on_both_backends_and_plays_away_actions_only_where_learned():
    from dataclasses import replace
    from envs.config import model_config
    tasks = [busy_env3(2, opponents="learn"), replace(busy_env3(2), opponents=["keeper", "chase"])]
    cfg = model_config(tasks)
    c, b, other = (ComposerVecEnv(cfg, 2, 3, tasks=tasks), BatchVecEnv(cfg, 2, 3, nthread=1, tasks=tasks),
                   BatchVecEnv(cfg, 2, 3, nthread=1, tasks=tasks))
    for env in (c, b, other):
        env.draw_tasks = alternating(2)
        env.reset()
    rng, played = np.random.default_rng(5), set()
    for t in range(150):
        a, away = rng.uniform(-1, 1, (2, 2, 3)), rng.uniform(-1, 1, (2, 2, 3))
        scripted = b.task == 1  # other's away actions differ where the defenders are scripted
        elsewhere = np.where(scripted[:, None, None], rng.uniform(-1, 1, (2, 2, 3)), away)
        oc, ec, _ = c.step(a, away)
        ob, eb, _ = b.step(a, away)
        oo, eo, _ = other.step(a, elsewhere)
        np.testing.assert_allclose(ob, oc, atol=1e-7, err_msg=f"attackers, step {t}")
        np.testing.assert_allclose(b.away_obs, c.away_obs, atol=1e-7, err_msg=f"defenders, step {t}")
        np.testing.assert_array_equal(eb.task, ec.task)
        np.testing.assert_array_equal(oo, ob)  # scripted defenders ignored the away actions
        played |= {(i, int(k)) for i, k in enumerate(eb.task)}
    assert played == {(0, 0), (0, 1), (1, 0), (1, 1)}  # both tasks in both environments


def test_the_defenders_view_is_mirrored_and_their_pieces_are_where_the_layout_says():
    cfg = busy_env3(2, opponents="learn")
    env = BatchVecEnv(cfg, 1, 0, nthread=1)
    env.reset()
    sl, obs = layout.slices(0, True, away=True), env.away_obs[0]
    mid = (env.away_goal[0] + env.away_goal[1]) / 2  # the away goal's centre, by hand from its box
    for k in range(2):  # each defender faces -x (heading about pi): its own goal, the away goal at +x, is behind it
        root, xmat = env.xpos[0, env.def_root[k]], env.xmat[0, env.def_root[k]].reshape(3, 3)
        own = obs[k, sl["team_goal_mid"]]
        np.testing.assert_allclose(own, (mid - root) @ xmat, atol=1e-6)
        assert own[0] < 0 < obs[k, sl["opponent_goal_mid"]][0]
        # the attackers are its opponents, the other defender its teammate (present)
        for a in range(2):
            rel = (env.xpos[0, env.L.root[a]] - root) @ xmat
            np.testing.assert_allclose(obs[k, sl[f"opponent_{a}_ego_position"]], rel, atol=1e-6)
        other = env.xpos[0, env.def_root[1 - k]]
        np.testing.assert_allclose(obs[k, sl["teammate_0_ego_position"]], (other - root) @ xmat, atol=1e-6)
        assert obs[k, sl["teammate_0_present"]][0] == 1.0 and obs[k, sl["time_left"]][0] == 1.0
    att = env._observe()[0]  # and the attackers, facing +x, have their own goal behind them
    assert att[0, layout.slices(2)["team_goal_mid"]][0] < 0 < att[0, layout.slices(2)["opponent_goal_mid"]][0]
    # one defender: no teammate, its slot zeros with presence 0
    alone = BatchVecEnv(busy_env3(1, opponents="learn"), 1, 0, nthread=1)
    alone.reset()
    mate = alone.away_obs[0, 0, np.r_[sl["teammate_0_present"], sl["teammate_0_ego_position"], sl["teammate_0_ego_linear_velocity"]]]
    assert not mate.any()


def test_zero_sum_the_defenders_returns_are_minus_the_attackers_extrinsic_returns_with_a_goal(tmp_path):
    cfg = busy_env3(2, opponents="learn", success="goal")
    env = BatchVecEnv(cfg, 2, 5, nthread=1)
    reward = TaskRewards([Reward(RewardConfig(name="t", terms={"goal": {"weight": 10.0},
                                                               "first_touch": {"weight": 1.0}}))])
    env.reset()
    ext, away, goals = np.zeros(2), np.zeros(2), 0
    for _ in range(250):
        _, ev, _ = env.step(np.tile(np.array(FORWARD), (2, 2, 1)), np.zeros((2, 2, 3)))
        per_term = reward(ev)
        ext += reward.extrinsic(per_term)
        away += AwayReward("zero_sum")(reward.extrinsic(per_term), ev)
        own = AwayReward({"terms": {"goal": {"weight": -10.0}, "ball_out": {"weight": 1.0}}})(reward.extrinsic(per_term), ev)
        np.testing.assert_array_equal(own, -10.0 * ev.goal + 1.0 * ev.ball_out)
        goals += int(ev.goal.sum())
        assert (AwayReward("zero_sum")(reward.extrinsic(per_term), ev)[ev.goal] == -10.0).all()
    assert goals > 0 and np.allclose(away, -ext) and (away < 0).any()
    # a whole run: every episode's row pays the defenders minus the attackers' extrinsic return
    out = tmp_path / "zero_sum"
    res = run([*SELFPLAY, f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = rows(out / "metrics.csv")
    assert len(metrics) == 24 and {(r["attackers"], r["opponent"]) for r in metrics} == {("attackers", "defenders")}
    assert all(float(r["away_return"]) == -float(r["extrinsic"]) for r in metrics)
    assert len(rows(out / "away_updates.csv")) >= 2 and len(rows(out / "updates.csv")) >= 2


def test_alternate_only_the_learning_team_updates_and_it_swaps_every_team_change_episodes(tmp_path):
    out = tmp_path / "alt"
    res = run([*SELFPLAY, "opponent.schedule=alternate", "opponent.team_change=8",
               "curriculum.stages.train.episodes=32", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    window = lambda episode: (int(episode) - 1) // 8  # episodes 1-8: attackers, 9-16: defenders, ...
    att, away = rows(out / "updates.csv"), rows(out / "away_updates.csv")
    assert att and away
    # an update's row counts the episodes ended by then: its step lies in its team's window (or
    # at the swap, the episode that ended it)
    assert all(window(r["episode"]) % 2 == 0 or int(r["episode"]) % 8 == 0 for r in att), att
    assert all(window(r["episode"]) % 2 == 1 or int(r["episode"]) % 8 == 0 for r in away), away
    assert "the defenders learn, the others play frozen" in res.stderr
    assert "the attackers learn, the others play frozen" in res.stderr


def test_alternate_changes_only_the_learning_teams_parameters():
    """In-process: over steps while the attackers learn, the defenders' weights stay as they were."""
    cfg = OpponentConfig(schedule="alternate", team_change=2)
    team = AwayTeam(cfg, {"name": "ppo", "rollout_steps": 4, "epochs": 1, "minibatches": 1}, 2, 2, True, 0, 1)
    before = [p.detach().clone() for p in team.agent.parameters()]
    assert team.learns("attackers") and not team.learns("defenders")
    obs = np.random.default_rng(0).standard_normal((2, 2, layout.obs_dim(0, True, away=True)))
    ev = type("Ev", (), {"terminated": np.zeros(2, bool), "timeout": np.zeros(2, bool)})
    for _ in range(8):
        a = team.act(obs)
        assert team.record(obs, a, np.ones(2), ev, obs) is None  # frozen: no transition taken
    assert all(np.array_equal(p.detach(), q) for p, q in zip(team.agent.parameters(), before))
    assert team.episodes_done(1) is None and team.episodes_done(1) == "defenders" and team.learns("defenders")
    team.agent.start_stage(2, 10, reset_optimizer=False)
    due = [team.record(obs, team.act(obs), np.ones(2), ev, obs) for _ in range(4)]
    assert [u() for u in due if u is not None]  # now it learns, and its weights move
    assert not all(np.array_equal(p.detach(), q) for p, q in zip(team.agent.parameters(), before))


def test_kill_9_during_self_play_resumes_row_for_row(tmp_path):
    """With snapshot pools and pfsp: the same rows, ratings and pool after a kill -9 and resume, in place
    and from a copy published --resumable and restored in another directory."""
    ref, out = tmp_path / "ref", tmp_path / "killed"
    res = run([*POOLED, f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    proc = start([*POOLED, f"hydra.run.dir={out}"])
    kill_when(proc, out / "checkpoints" / "last.pt", lambda st: st["mid_stage"] and st["progress"]["episodes"] >= 10)
    assert not (out / "summary.json").exists()
    # published with its checkpoint and pool (a directory store), restored elsewhere: it resumes there too
    pub, moved = tmp_path / "published", tmp_path / "elsewhere"
    res = run(["results.publish", str(out), str(pub), "--resumable", "--store", str(tmp_path / "store")], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    res = run(["results.restore", str(pub), str(moved), "--store", str(tmp_path / "store")], script="-m")
    assert res.returncode == 0 and "1 to resume" in res.stdout, res.stdout + res.stderr[-2000:]
    snapshots = lambda d, files="*.pt": sorted(p.name for p in (d / "pool").glob(files))  # noqa: E731
    assert snapshots(moved) == snapshots(out)  # the snapshots, not a file the kill left half written
    for resumed in (out, moved):
        res = run([f"resume={resumed}"])
        assert res.returncode == 0, res.stderr[-2000:]
        for name in ("metrics.csv", "eval.csv", "updates.csv", "away_updates.csv", "ratings.csv"):
            assert rows(resumed / name) == rows(ref / name), (resumed.name, name)
        assert snapshots(resumed, "*") == snapshots(ref, "*")
        for p in (ref / "pool").iterdir():
            a, b = (torch.load(d / "pool" / p.name, weights_only=True)["agent"]["actor"] for d in (ref, resumed))
            assert all(torch.equal(a[k], b[k]) for k in a), p.name
    assert {r["attackers"] for r in rows(out / "metrics.csv")} > {"attackers"}  # snapshots did play


@pytest.mark.parametrize("override,needle", [
    (["opponent.schedule=sometimes"], "opponent.schedule='sometimes': allowed simultaneous, alternate"),
    (["opponent.team_change=0"], "opponent.team_change=0: must be a whole number of episodes >= 1"),
    (["opponent.reward=shaped"], "opponent.reward='shaped': allowed zero_sum"),
    (["opponent.reward={terms:{kick:{weight:1}}}"], "opponent.reward.terms.kick: unknown term"),
    (["opponent.reward={weights:{goal:1}}"], "opponent.reward: unknown key weights"),
    (["+opponent.agent.bogus=1"], "opponent.agent.bogus: not an option of agent 'ppo'"),
    (["+opponent.agent.name=sac"], "opponent.agent.name='sac': allowed"),
    (["env.opponents=[learn,chase]"], "has learned and scripted defenders"),
    (["opponent.schedule=alternate", "opponent.latest_ratio=1.5"], "opponent.latest_ratio=1.5: must be a probability in [0, 1]"),
    (["opponent.latest_ratio=0.5"], "opponent.latest_ratio=0.5: snapshots play only for a frozen team"),
    (["opponent.window=0"], "opponent.window=0: must be a whole number >= 1"),
    (["opponent.snapshot_every=0"], "opponent.snapshot_every=0: must be a whole number >= 1"),
    (["opponent.sampler=best"], "opponent.sampler='best': unknown sampler; allowed: uniform, pfsp"),
    (["opponent.sampler={name:pfsp,weighting:cubic}"], "opponent.sampler.weighting='cubic': must be one of squared, variance"),
    (["opponent.sampler={name:uniform,floor:0.1}"], "opponent.sampler.floor: not an option of sampler 'uniform'"),
    (["opponent.elo_k=0"], "opponent.elo_k=0.0: must be a number > 0"),
    (["env.opponents=saved"], "env.opponents saved plays a finished self-play run's defenders: give opponent.saved"),
    (["opponent.saved=runs/nowhere"], "opponent.saved=runs/nowhere: no task plays opponent `saved`"),
    (["env.opponents=saved", "opponent.saved=runs/nowhere"], "opponent.saved: runs/nowhere: no such run directory"),
])
def test_bad_self_play_options_are_one_line_and_exit_2(override, needle, tmp_path):
    res = run([*SELFPLAY, *override, f"hydra.run.dir={tmp_path / 'bad'}"])
    assert res.returncode == 2, res.stderr[-1500:]
    assert needle in res.stderr and len([line for line in res.stderr.splitlines() if line.strip()]) == 1, res.stderr
    assert not (tmp_path / "bad" / "metrics.csv").exists()


def test_pfsp_weights_are_the_formula_with_its_floor_and_uniform_when_all_are_zero():
    w = np.array([0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(pfsp(w, "squared"), (1 - w) ** 2 / ((1 - w) ** 2).sum())
    np.testing.assert_allclose(pfsp(w, "variance"), w * (1 - w) / (w * (1 - w)).sum())
    floored = np.maximum(w * (1 - w), 0.1)
    np.testing.assert_allclose(pfsp(w, "variance", floor=0.1), floored / floored.sum())
    np.testing.assert_allclose(pfsp(np.ones(3), "squared"), np.full(3, 1 / 3))  # beaten every time: uniform


def test_elo_by_hand_and_what_one_side_gains_the_other_loses():
    elo = Elo(k=16, initial=1200)
    assert elo.game("attackers", "defenders", True) == pytest.approx(8.0)  # even: E = 0.5
    assert elo.rating("attackers") == 1208 and elo.rating("defenders") == 1192
    expected = 1 / (1 + 10 ** ((1192 - 1208) / 400))
    assert elo.game("attackers", "defenders", False) == pytest.approx(-16 * expected)
    assert elo.rating("attackers") + elo.rating("defenders") == pytest.approx(2400)
    elo.copy("defenders", "defenders#1")
    assert elo.rating("defenders#1") == elo.rating("defenders") and elo.games["defenders#1"] == 0
    total, rng = sum(elo.ratings.values()), np.random.default_rng(0)
    for _ in range(200):
        elo.game("attackers", rng.choice(["defenders", "defenders#1"]), bool(rng.random() < 0.3))
    assert sum(elo.ratings.values()) == pytest.approx(total) and elo.rating("defenders#1") != elo.rating("defenders")
    assert elo.games["attackers"] == 202 and elo.games["defenders"] + elo.games["defenders#1"] == 202


def tiny_team(tmp_path, **options):
    cfg = OpponentConfig(schedule="alternate", team_change=1000, latest_ratio=0.3, snapshot_every=1, window=3, **options)
    agent = {"name": "ppo", "rollout_steps": 4, "epochs": 1, "minibatches": 1}
    return AwayTeam(cfg, agent, 2, 4, True, 0, 1, attackers=None, run_dir=tmp_path,
                    attacker_layout={"dim": 1}), agent


def test_the_pool_keeps_window_snapshots_and_deletes_files_only_when_pruned(tmp_path):
    team, _ = tiny_team(tmp_path)
    for _ in range(5):  # five defender updates: snapshots 1..5, the last three kept
        team.updated("defenders")
    assert team.pools["defenders"].ids == [3, 4, 5]
    files = lambda: sorted(p.name for p in (tmp_path / "pool").iterdir())
    assert files() == [f"defenders_{k}.pt" for k in range(1, 6)]  # until a checkpoint no longer names them
    team.prune()
    assert files() == ["defenders_3.pt", "defenders_4.pt", "defenders_5.pt"]
    assert set(team.elo.ratings) == {"defenders#3", "defenders#4", "defenders#5"}
    # a resumed pool reads its players back from the files: the same policy
    state = team.state_dict()
    again, _ = tiny_team(tmp_path)
    again.load_state_dict(state)
    obs = np.random.default_rng(1).standard_normal((4, 2, layout.obs_dim(0, True, away=True))).astype(np.float32)
    for k in (3, 4, 5):
        a = team.pools["defenders"].players[k].policy(obs, greedy=True, rng=None)
        np.testing.assert_array_equal(a, again.pools["defenders"].players[k].policy(obs, greedy=True, rng=None))


def test_a_snapshot_of_another_layout_is_one_clear_error(tmp_path):
    from curriculum.run_dir import RunDirError
    team, _ = tiny_team(tmp_path)
    team.updated("defenders")
    pool = Pool("defenders", tmp_path, 3, 8, lambda: None)
    with pytest.raises(RunDirError, match="defenders_1.pt was written for observation layout"):
        pool.load_state_dict(team.pools["defenders"].state_dict(), {"dim": 999, "history_obs": True})
    (tmp_path / "pool" / "defenders_1.pt").write_bytes(b"not a snapshot")
    with pytest.raises(RunDirError, match="defenders_1.pt: snapshot is corrupt"):
        pool.load_state_dict(team.pools["defenders"].state_dict(), team.layouts["defenders"])


@pytest.mark.parametrize("sampler", ["uniform", {"name": "pfsp", "weighting": "squared"}])
def test_the_frozen_team_plays_its_latest_at_latest_ratio_else_a_snapshot_by_the_sampler(tmp_path, sampler):
    team, _ = tiny_team(tmp_path, sampler=sampler)
    team.state["learning"] = "attackers"  # the defenders are frozen and play from their pool
    for _ in range(3):
        team.updated("defenders")
    pool = team.pools["defenders"]
    for k, won in ((1, [1] * 8), (2, [1, 0] * 4), (3, [0] * 8)):  # the attackers' results against each
        pool.results[k].extend(won)
    draws = []
    for _ in range(4000):
        team._draw(0)
        draws.append(int(team.who[0]))
    draws = np.array(draws)
    assert abs((draws == 0).mean() - 0.3) < 0.03
    seen = np.array([(draws == k).sum() for k in (1, 2, 3)]) / (draws > 0).sum()
    want = np.full(3, 1 / 3) if sampler == "uniform" else pfsp(np.array([1.0, 0.5, 0.0]), "squared")
    np.testing.assert_allclose(seen, want, atol=0.04)
    assert team.playing(0)[0] == "attackers" and team.playing(0)[1] == ("defenders" if not team.who[0]
                                                                         else f"defenders#{team.who[0]}")


def test_anchors_play_the_defender_learner_against_a_finished_runs_attackers_each_evaluation(tmp_path, finished):
    still = finished / "still"
    out = tmp_path / "anchored"
    res = run([*SELFPLAY, f"opponent.anchors=[{still},{{name:again,run:{still}}},{{scripted:relay}},"
               "{name:slow,scripted:{name:relay,speed:0.5}}]", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    evals = rows(out / "eval.csv")
    assert len(evals) == 3
    for r in evals:  # the defenders' win rate over eval.episodes=2 games against each anchor
        assert {float(r[f"defended_{a}"]) for a in ("still", "again", "relay", "slow")} <= {0.0, 0.5, 1.0}
        assert float(r["rating_attackers"]) + float(r["rating_defenders"]) == pytest.approx(2400, abs=0.01)
    ratings = rows(out / "ratings.csv")
    assert {r["player"] for r in ratings} == {"attackers", "defenders"}
    assert int(ratings[-1]["games"]) == 24  # every training episode was a game
    warned = (finished / "still.stderr").read_text()
    assert "stepwise: warning: opponent.anchors not played: the final task's defenders are scripted" in warned
    assert not [k for k in rows(still / "eval.csv")[0] if k.startswith("defended_")]
    for bad, needle in (([f"opponent.anchors=[{tmp_path / 'nowhere'}]"], "opponent.anchors[0]: "),
                        ([f"opponent.anchors=[{still}]", "env.history_obs=false"], "an anchor needs the same"),
                        (["opponent.anchors=[{scripted:rely}]", "env.opponents=chase"],
                         "opponent.anchors[0].scripted='rely': unknown scripted attacker; registered: relay"),
                        ([f"opponent.anchors=[{{run:{still},scripted:relay}}]"], "give run or scripted")):
        res = run([*SELFPLAY, *bad, f"hydra.run.dir={tmp_path / 'bad'}"])
        assert res.returncode == 2 and needle in res.stderr, res.stderr[-1500:]
        assert len([line for line in res.stderr.splitlines() if line.strip()]) == 1, res.stderr
        assert not (tmp_path / "bad" / "metrics.csv").exists()


def test_crossplay_plays_every_attacker_run_against_every_defender_member_and_refuses_bad_ones(tmp_path, finished):
    sp = finished / "sp"
    out = tmp_path / "cp"
    res = run(["results.crossplay", "--attackers", str(sp), "relay", "--defenders", str(sp), "still", "keeper+chase@0.5",
               "--episodes", "3", "--out", str(out), "--baseline", "relay"], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    pairs, cells = rows(out / "crossplay_pairs.csv"), rows(out / "crossplay.csv")
    others = [p for p in pairs if p["attacker_run"] != p["defender"]]  # a self-play run's own defenders left out
    per_run = lambda a: [np.mean([np.mean([float(p["success_rate"]) for p in others if p["attacker_run"] == run
                                           and p["defenders"] == d]) for d in ("sp", "still", "keeper+chase@0.5")])
                         for run in dict.fromkeys(p["attacker_run"] for p in pairs if p["attackers"] == a)]
    means = {c["attackers"]: c for c in cells if c["defenders"] == "mean"}
    assert set(means) == {"all runs", "relay (scripted)"}
    for a, c in means.items():  # each run's mean over the three groups, then over the row's runs
        assert float(c["success"]) == pytest.approx(np.mean(per_run(a))) and c["baseline"] == "relay (scripted)"
    diff = float(means["all runs"]["diff"])  # the learned attackers less the scripted relay, with its CI and p
    assert diff == pytest.approx(np.mean(per_run("all runs")) - np.mean(per_run("relay (scripted)")))
    assert float(means["all runs"]["diff_ci_low"]) <= diff <= float(means["all runs"]["diff_ci_high"])
    assert 0 < float(means["all runs"]["diff_p"]) <= 1 and means["relay (scripted)"]["diff"] == ""
    own = [float(p["success_rate"]) for p in pairs if p["attacker_run"] == p["defender"]]
    assert len(own) == 2 and f"the 2 pairs of a self-play run's attackers against its own defenders, trained together " \
        f"(their mean success {np.mean(own):.3f})" in (out / "crossplay.md").read_text()
    assert "Differences from the attackers `relay (scripted)`" in (out / "crossplay.md").read_text()
    assert "Scripted attackers (`relay (scripted)`): each a fixed policy played from every attacker run's episode " \
        "starts, so a row's runs are those starts" in (out / "crossplay.md").read_text()
    cells = [c for c in cells if c["defenders"] != "mean"]
    # (2 attacker runs + the scripted relay on each run's starts) x (2 learned defender runs + 2 scripted settings)
    assert len(pairs) == 16 and {p["defenders"] for p in pairs} == {"sp", "still", "keeper+chase@0.5"}
    assert {p["defender"] for p in pairs if p["defenders"] == "sp"} == {str(sp / "0"), str(sp / "1")}
    assert {p["attacker_run"] for p in pairs if p["attackers"] == "relay (scripted)"} == \
        {f"relay on {sp / '0'}", f"relay on {sp / '1'}"}
    for c in cells:  # each attacker run meets one member of "sp" besides its own, and each scripted setting once
        mine = [float(p["success_rate"]) for p in others if p["defenders"] == c["defenders"] and p["attackers"] == c["attackers"]]
        assert float(c["success"]) == pytest.approx(np.mean(mine))
        assert float(c["ci_low"]) <= float(c["success"]) <= float(c["ci_high"]) and c["attacker_runs"] == "2"
    table = (out / "crossplay.md").read_text()
    assert "| attackers | runs | sp | still | keeper+chase@0.5 | mean |" in table and "| relay (scripted) | 2 |" in table
    assert (out / "crossplay.png").stat().st_size > 1000
    # --resume after a stop: the pairs held for these --episodes are read back, the others played again
    lines = (out / "crossplay_pairs.csv").read_text().splitlines()
    from curriculum.provenance import cpu
    here = f"{cpu()['model']} ({cpu()['torch_capability']})"
    assert {p["cpu"] for p in pairs} == {here}  # the CPU that played each pair
    lines[1] = lines[1].rsplit(",", 2)[0] + ",0.125,Other CPU (AVX512)"  # read back, not played: it stays, as it was
    lines[2] = lines[2].replace(",3,0,", ",99,0,")  # played with other --episodes: played again
    (out / "crossplay_pairs.csv").write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:9])  # the last cut short
    res = run(["results.crossplay", "--attackers", str(sp), "relay", "--defenders", str(sp), "still", "keeper+chase@0.5",
               "--episodes", "3", "--out", str(out), "--resume"], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"14 of 16 pairs read back from {out / 'crossplay_pairs.csv'}; some played on another CPU kind " \
        f"(Other CPU (AVX512)), this one is {here}" in res.stderr
    again = rows(out / "crossplay_pairs.csv")
    assert again[0] == {**pairs[0], "success_rate": "0.125", "cpu": "Other CPU (AVX512)"} and again[1:] == pairs[1:]
    # two processes side by side play every pair alike
    res = run(["results.crossplay", "--attackers", str(sp), "relay", "--defenders", str(sp), "still", "keeper+chase@0.5",
               "--episodes", "3", "--out", str(tmp_path / "jobs"), "--jobs", "2", "--baseline", "relay"], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    assert rows(tmp_path / "jobs" / "crossplay_pairs.csv") == pairs
    assert (tmp_path / "jobs" / "crossplay.md").read_text() == table
    # a study's directory as defenders: its self-play runs play, the run against cones is left out, said
    res = run(["results.crossplay", "--attackers", str(finished / "still"), "--defenders", str(finished),
               "--episodes", "1", "--out", str(tmp_path / "study")], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    assert {p["defender"] for p in rows(tmp_path / "study" / "crossplay_pairs.csv")} == {str(sp / "0"), str(sp / "1")}
    assert "1 of its 3 finished runs have no learned defenders and are left out" in res.stderr
    assert "Scripted attackers" not in (tmp_path / "study" / "crossplay.md").read_text()  # none given
    still = finished / "still"
    for bad, needle in ((["--defenders", str(still)], "no stage of its curriculum has learned defenders"),
                        (["--defenders", "kicker@1"], "'kicker' is neither a directory nor a scripted opponent"),
                        (["--defenders", "chase@fast"], "the speed after @ must be a number"),
                        (["--defenders", "chase", "--episodes", "0"], "--episodes 0: must be >= 1"),
                        (["--defenders", "chase", "--jobs", "0"], "--jobs 0: must be >= 1"),
                        (["--defenders", "chase", "--resume"], "--resume continues the crossplay_pairs.csv of an --out"),
                        (["--defenders", "chase", "--baseline", "kicker"],
                         "--baseline 'kicker' matches 0 attacker rows; give one of: all runs"),
                        (["relay@2", "--defenders", "chase"], "--attackers relay@2.speed=2.0: must be a number in [0, 1]"),
                        (["dribbler", "--defenders", "chase"], "--attackers dribbler: neither a directory nor a scripted")):
        res = run(["results.crossplay", "--attackers", str(sp), *bad], script="-m")
        assert res.returncode == 2 and needle in res.stderr, res.stderr[-1500:]


def test_a_finished_runs_defenders_play_a_stage_frozen_and_the_run_resumes_row_for_row(tmp_path, finished):
    """cones -> a finished self-play run's defenders (saved) -> learned defenders, killed in the saved stage."""
    from curriculum.away import OpponentConfig, saved_team
    from curriculum.checkpoint import read
    first = finished / "sp" / "0"
    agent = saved_team(OpponentConfig(saved=str(first)), 2, True)  # its away learner's last weights
    away = read(first / "checkpoints" / "last.pt", "test")["away"]["agent"]["actor"]
    assert all(torch.equal(v, agent.actor.state_dict()[k]) for k, v in away.items())
    staged = [*(a for a in SELFPLAY if not a.startswith("curriculum")), "curriculum=to_selfplay", "curriculum.episodes_scale=0.0012", "curriculum.stages.scripted.env.opponents=saved",
              f"opponent.saved={first}"]
    ref, out = tmp_path / "ref", tmp_path / "killed"
    res = run([*staged, f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = rows(ref / "metrics.csv")
    by_stage = {}
    for r in metrics:
        by_stage.setdefault(r["stage_name"], set()).add((r["attackers"], r["opponent"]))
    assert by_stage["no_defenders"] == {("attackers", "still")} and by_stage["scripted"] == {("attackers", "saved")}
    assert by_stage["selfplay"] == {("attackers", "defenders")}
    for r in metrics:  # the saved defenders' return is minus the attackers' extrinsic one, as the learner's
        if r["stage_name"] in ("scripted", "selfplay"):
            assert float(r["away_return"]) == pytest.approx(-float(r["extrinsic"]))
    proc = start([*staged, f"hydra.run.dir={out}"])
    kill_when(proc, out / "checkpoints" / "last.pt", lambda st: st["mid_stage"] and st["progress"]["stage"] == 2)
    assert not (out / "summary.json").exists()
    assert run([f"resume={out}"]).returncode == 0
    for name in ("metrics.csv", "eval.csv", "updates.csv", "away_updates.csv"):
        assert rows(out / name) == rows(ref / name), name
    # defenders whose observation layout does not fit: one line, exit 2, nothing written
    res = run([*staged, "env.history_obs=false", f"hydra.run.dir={tmp_path / 'bad'}"])
    assert res.returncode == 2 and "observe with history_obs True, and this run's have False" in res.stderr, res.stderr
    assert not (tmp_path / "bad" / "metrics.csv").exists()


def test_the_defenders_reward_from_terms_of_their_own_pays_each_episode_its_events(tmp_path):
    out = tmp_path / "terms"
    res = run([*SELFPLAY, "env.time_limit=3.0", "opponent.reward={terms:{goal:{weight:-10},step:{weight:0.01}}}",
               f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    for r in rows(out / "metrics.csv"):  # a goal ends its episode: at most one, plus a cent a step
        want = -10 * int(r["goal"]) + 0.01 * int(r["length"])
        assert float(r["away_return"]) == pytest.approx(want), r


MIXED = """name: mixed_test
stages:
  mixed:
    episodes: 40
    env: {defenders: 2}
    tasks:
      learned: {env: {opponents: learn}}
      scripted: {env: {opponents: [keeper, chase]}}
"""


def test_a_stage_mixing_learned_and_scripted_defenders_rates_only_the_learned_and_resumes_row_for_row(tmp_path):
    """One stage, two tasks: learned defenders (with pools and pfsp) and scripted ones; killed, resumed."""
    (tmp_path / "curriculum").mkdir()
    (tmp_path / "curriculum" / "mixed_test.yaml").write_text(MIXED)
    args = ["--config-dir", str(tmp_path), *(a for a in POOLED if not a.startswith("curriculum")),
            "curriculum=mixed_test", "opponent.window=100"]  # no snapshot leaves: every game stays counted
    ref, out = tmp_path / "ref", tmp_path / "killed"
    res = run([*args, f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = rows(ref / "metrics.csv")
    learned = [r for r in metrics if r["task"] == "learned"]
    scripted = [r for r in metrics if r["task"] == "scripted"]
    assert learned and scripted and len(learned) + len(scripted) == 40
    assert {r["opponent"] for r in scripted} == {"keeper+chase@1"} and all(r["away_return"] == "0.0" for r in scripted)
    assert {r["opponent"].split("#")[0] for r in learned} == {"defenders"}
    assert all(float(r["away_return"]) == -float(r["extrinsic"]) for r in learned)
    # a rated game per episode of learned defenders, none for the scripted ones
    last = {r["player"]: int(r["games"]) for r in rows(ref / "ratings.csv")}  # each player's last row
    for side in ("attackers", "defenders"):
        assert sum(g for p, g in last.items() if p.startswith(side)) == len(learned), side
    assert rows(ref / "away_updates.csv") and rows(ref / "updates.csv")
    proc = start([*args, f"hydra.run.dir={out}"])
    kill_when(proc, out / "checkpoints" / "last.pt", lambda st: st["mid_stage"] and st["progress"]["episodes"] >= 12)
    assert run([f"resume={out}"]).returncode == 0
    for name in ("metrics.csv", "eval.csv", "updates.csv", "away_updates.csv", "ratings.csv"):
        assert rows(out / name) == rows(ref / name), name


def test_sigterm_during_self_play_waits_for_both_learners_rollouts_and_resume_matches(tmp_path):
    """Both teams learn (simultaneous), the defenders in rollouts of 4 steps against the attackers' 6:
    the stop waits for a step that ends both, so its checkpoint holds neither learner's partial rollout."""
    import signal
    import time

    from curriculum.checkpoint import read as read_checkpoint
    # long enough to be stopped mid-stage; no scheduled checkpoint, so resume finds the stop's
    args = [*SELFPLAY, "curriculum.stages.train.episodes=120", "checkpoint_every=1000",
            "+opponent.agent.rollout_steps=4", "eval.every=40"]
    ref, out = tmp_path / "ref", tmp_path / "stopped"
    res = run([*args, f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    proc = start([*args, f"hydra.run.dir={out}"])
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not (
            (out / "metrics.csv").exists() and len(rows(out / "metrics.csv")) >= 12):
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    stderr = proc.communicate(timeout=60)[1]
    assert proc.returncode == -15, stderr[-2000:]
    ck = read_checkpoint(out / "checkpoints" / "last.pt", "test")
    kept = len(rows(out / "metrics.csv"))
    assert 12 <= kept < 120 and ck["mid_stage"] and ck["progress"]["episodes"] == kept
    for side in (ck["agent"], ck["away"]["agent"]):
        assert side["cursor"] == 0 and all(len(v) == 0 for v in side["buf"].values())
    res = run([f"resume={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    for name in ("metrics.csv", "eval.csv", "updates.csv", "away_updates.csv", "ratings.csv"):
        assert rows(out / name) == rows(ref / name), name
