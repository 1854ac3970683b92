"""`chase`: run at where the ball will be, from its goal side, and kick it away when in reach."""
import numpy as np

from opponents.registry import opponent
from opponents.steering import drive_to, unit

TOP_SPEED = 2.4  # m/s: BoxHead at full roll (measured here), for the interception lead


@opponent("chase", "intercept the ball from the goal side and push or kick it away from the goal",
          lead=(1.0, (0.0, 2.0)), reach=(1.0, (0.0, 3.0)), kick=(0.0, (0.0, 1.0)))
def chase(scene, k, lead, reach, kick):
    pos = scene.defenders[:, k]
    dist = np.linalg.norm(scene.ball - pos, axis=-1)
    # lead x the time it would take to get there, capped: aim where the ball will be
    ahead = lead * np.minimum(dist / TOP_SPEED, 1.5)
    ball = scene.ball + scene.ball_vel * ahead[:, None]
    to_goal = unit(scene.goal - ball)
    # goal side (with a margin, so a defender level with the ball goes round it first)
    goal_side = np.linalg.norm(scene.goal - pos, axis=-1) < np.linalg.norm(scene.goal - ball, axis=-1) - 0.3
    # goal side: run through the ball, pushing it away from the goal; else go round it to that side
    rel = pos - ball
    side = np.where(to_goal[:, 0] * rel[:, 1] - to_goal[:, 1] * rel[:, 0] >= 0, 1.0, -1.0)
    perp = np.stack([-to_goal[:, 1], to_goal[:, 0]], -1)
    around = ball + 1.2 * to_goal + 1.0 * side[:, None] * perp
    through = ball - 0.5 * to_goal
    roll, steer = drive_to(scene, k, np.where(goal_side[:, None], through, around))
    return roll, steer, np.where(goal_side & (dist < reach), kick, 0.0)
