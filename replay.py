"""Watch a run's policy: python replay.py <run dir> [--checkpoint PATH] [--episodes 4]
[--defenders K] [--opponents SPEC] [--opponent-speed S] [--seed S] [--out DIR] [--no-video]
[--frame-every 4] [--size 320x240]

Plays episodes on the run's final task (or with K defenders, playing the --opponents policies:
a name or a YAML list, as env.opponents takes) on the composer backend and
writes, to --out (default <run dir>/replay/):
  episode_<k>.png  top-down: the pitch and goals, every walker's path, the ball's path,
                   each touch (where a contact began) marked with who touched, how the
                   episode ended;
  episode_<k>.gif  MuJoCo's own rendering (a camera above the attacking half), one frame every
                   --frame-every control steps with a timeline bar along the bottom,
                   where a GL backend exists (MUJOCO_GL=osmesa
                   after `apt-get install libosmesa6`, or egl). Without one the PNGs are
                   still written, one line says how to get videos, and the exit code is 3.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")  # offscreen rendering where libOSMesa exists

import numpy as np  # noqa: E402

NO_VIDEO = 3
FIELD, GOAL_Y, GOAL_DEPTH = (6.667, 3.667), 2.97, 0.8
CAMERA = {"lookat": (2.5, 0.0, 0.0), "distance": 11.0, "azimuth": 90.0, "elevation": -65.0}  # the attacking half


class ReplayError(RuntimeError):
    """Bad input: the message says what is wrong."""


def load_policy(run_dir: Path, checkpoint: Path, defenders, opponents=None, speed=None):
    import yaml
    from config_error import ConfigError
    from curriculum.evaluation import saved_policy
    from curriculum.run_dir import RunDirError

    try:
        opponents = None if opponents is None else yaml.safe_load(opponents)
        cfg, env, agent = saved_policy(run_dir, checkpoint, defenders, opponents, speed)
    except yaml.YAMLError:
        raise ReplayError(f"--opponents {opponents!r}: not a name or a YAML list such as '[keeper, chase]'") from None
    except (RunDirError, ConfigError) as e:
        raise ReplayError(str(e)) from None
    return cfg, env, agent, cfg.eval.greedy


def play(env_cfg, agent, greedy: bool, seed: int, frame_every: int, size, video: bool):
    """One episode: positions per step, touches, the end, and frames if `video`."""
    from envs.composer_backend import ComposerScenario

    sc = ComposerScenario(env_cfg, seed)
    rng = np.random.default_rng(seed)
    obs = sc.reset()
    ph, task = sc.physics, sc.task  # after reset: composer makes the physics then
    walkers = task.attackers + task.defenders
    where = lambda: ([ph.bind(w.root_body).xpos[:2].copy() for w in walkers], ph.bind(task.ball.geom).xpos[:2].copy())
    paths, ball = [[p] for p in where()[0]], [where()[1]]
    frames, touches, touching = [], [], np.zeros(2, bool)
    camera = None
    if video:  # the arena's own top_down camera sits beyond the far clipping plane of this pitch
        from dm_control.mujoco.engine import MovableCamera
        camera = MovableCamera(ph, height=size[1], width=size[0])
        camera.set_pose(lookat=np.array(CAMERA["lookat"]), distance=CAMERA["distance"],
                        azimuth=CAMERA["azimuth"], elevation=CAMERA["elevation"])

    def render():  # with a timeline bar along the bottom: how far into the episode's time limit
        frame = camera.render().copy()
        frame[-3:, :max(1, size[0] * sc.steps // env_cfg.max_steps)] = 255
        frames.append(frame)
    if video:
        render()
    while True:
        obs, ev = sc.step_events(agent.policy(obs[None], greedy, rng)[0])
        walkers_xy, ball_xy = where()
        for p, xy in zip(paths, walkers_xy):
            p.append(xy)
        ball.append(ball_xy)
        touches += [(i, ball_xy) for i in np.flatnonzero(ev.touch[0] & ~touching)]  # where a contact began
        touching = ev.touch[0].copy()
        if video and sc.steps % frame_every == 0:
            render()
        if ev.done[0]:
            end = "goal" if ev.goal[0] else "own goal" if ev.own_goal[0] else "ball out" if ev.ball_out[0] else "timeout"
            sc.env.close()
            return dict(paths=[np.array(p) for p in paths], ball=np.array(ball), touches=touches, end=end,
                        success=bool(ev.success[0]), steps=sc.steps, frames=frames,
                        attackers=len(task.attackers))


def draw(ep: dict, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(8, 5.2))
    fx, fy = FIELD
    ax.add_patch(Rectangle((-fx, -fy), 2 * fx, 2 * fy, fill=True, color="#d9f0d3", zorder=0))
    ax.add_patch(Rectangle((-fx, -fy), 2 * fx, 2 * fy, fill=False, color="white", lw=2))
    ax.plot([0, 0], [-fy, fy], color="white", lw=1.5)
    for x0, label in ((fx, "opponents' goal"), (-fx - GOAL_DEPTH, "own goal")):
        ax.add_patch(Rectangle((x0, -GOAL_Y), GOAL_DEPTH, 2 * GOAL_Y, fill=False, color="black", lw=2, hatch="//"))
        ax.text(x0 + GOAL_DEPTH / 2, GOAL_Y + 0.15, label, ha="center", fontsize=8)
    colours = ["tab:blue", "tab:cyan", "tab:red", "tab:orange"]
    for k, p in enumerate(ep["paths"]):
        who = f"attacker {k}" if k < ep["attackers"] else f"defender {k - ep['attackers']}"
        c = colours[k % len(colours)]
        ax.plot(p[:, 0], p[:, 1], color=c, lw=1.5, label=who)
        ax.plot(*p[0], "o", color=c, ms=7)
    b = ep["ball"]
    ax.plot(b[:, 0], b[:, 1], color="black", lw=1, ls="--", label="ball")
    ax.plot(*b[0], "o", color="white", mec="black", ms=8)
    for i, xy in ep["touches"]:
        ax.plot(*xy, "*", color=colours[i], mec="black", ms=12)
    if ep["touches"]:  # one legend entry per attacker that touched
        for i in sorted({i for i, _ in ep["touches"]}):
            ax.plot([], [], "*", color=colours[i], mec="black", ms=12, label=f"touch by attacker {i}")
    ax.plot(*b[-1], "X", color="black", ms=12, label=ep["end"])
    ax.set_xlim(-fx - 1.2, fx + 1.2)
    ax.set_ylim(-fy - 0.6, fy + 0.8)
    ax.set_aspect("equal")
    ax.set_title(title + f"\n{ep['end']} after {ep['steps']} steps: {'success' if ep['success'] else 'no success'}")
    ax.legend(loc="lower left", fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="replay.py", description=__doc__.splitlines()[0])
    p.add_argument("run_dir", type=Path)
    p.add_argument("--checkpoint", type=Path, help="default: <run dir>/checkpoints/last.pt")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--defenders", type=int, help="default: the run's final stage")
    p.add_argument("--opponents", help="the defenders' policies, as env.opponents (default: the final task's)")
    p.add_argument("--opponent-speed", type=float, help="as env.opponent_speed (default: the final task's)")
    p.add_argument("--seed", type=int, default=0, help="episode k uses seed S + k")
    p.add_argument("--out", type=Path, help="default: <run dir>/replay")
    p.add_argument("--no-video", action="store_true", help="the PNGs only")
    p.add_argument("--frame-every", type=int, default=4, help="control steps between video frames (4: 10 fps)")
    p.add_argument("--size", default="320x240", help="video frame WIDTHxHEIGHT")
    args = p.parse_args(argv)
    try:
        if args.episodes < 1 or args.frame_every < 1:
            raise ReplayError("--episodes and --frame-every must be >= 1")
        try:
            size = tuple(int(v) for v in args.size.lower().split("x"))
            assert len(size) == 2 and min(size) > 0
        except (ValueError, AssertionError):
            raise ReplayError(f"--size {args.size}: expected WIDTHxHEIGHT, e.g. 320x240") from None
        if not args.run_dir.is_dir():
            raise ReplayError(f"{args.run_dir}: no such run directory")
        cfg, env_cfg, agent, greedy = load_policy(args.run_dir, args.checkpoint, args.defenders, args.opponents,
                                                  args.opponent_speed)
    except ReplayError as e:
        print(f"replay.py: error: {e}", file=sys.stderr)
        return 2
    out = args.out or args.run_dir / "replay"
    out.mkdir(parents=True, exist_ok=True)
    video, why = not args.no_video, None
    for k in range(args.episodes):
        try:
            ep = play(env_cfg, agent, greedy, args.seed + k, args.frame_every, size, video)
        except Exception as e:  # no GL: dm_control raises from render (the type depends on the backend)
            if not video or "render" not in repr(e).lower() and "gl" not in repr(e).lower():
                raise
            video, why = False, f"{type(e).__name__}: {str(e).splitlines()[0][:120]}"
            ep = play(env_cfg, agent, greedy, args.seed + k, args.frame_every, size, False)
        from opponents import label, resolve
        against = label(resolve(env_cfg.opponents, env_cfg.opponent_speed, env_cfg.defenders, env_cfg.max_defenders))
        title = f"{args.run_dir.name}: {env_cfg.defenders} defender(s) ({against}), seed {args.seed + k}"
        draw(ep, out / f"episode_{k}.png", title)
        written = [f"episode_{k}.png"]
        if ep["frames"]:
            import imageio.v2 as imageio
            imageio.mimsave(out / f"episode_{k}.gif", ep["frames"], duration=args.frame_every * env_cfg.control_timestep,
                            loop=0)
            written.append(f"episode_{k}.gif ({len(ep['frames'])} frames)")
        print(f"episode {k}: {ep['end']} after {ep['steps']} steps, {'success' if ep['success'] else 'no success'}; "
              f"wrote {', '.join(str(out / w) for w in written)}")
    if why:
        print(f"replay.py: no video: MuJoCo cannot render with MUJOCO_GL={os.environ['MUJOCO_GL']} ({why}); "
              "for videos run `apt-get install libosmesa6` and MUJOCO_GL=osmesa (or egl with a GPU); "
              "the PNGs are written", file=sys.stderr)
        return NO_VIDEO
    return 0


if __name__ == "__main__":
    sys.exit(main())
