"""`mark`: shadow an attacker (the nearest its goal, or the next with rank 1), goal-side of it."""
import numpy as np

from opponents.registry import opponent
from opponents.steering import drive_to, unit


@opponent("mark", "stay `gap` m goal-side of the attacker nearest the goal (rank 1: the other one)",
          gap=(1.0, (0.2, 5.0)), rank=(0.0, (0.0, 1.0)))
def mark(scene, k, gap, rank):
    near = np.linalg.norm(scene.attackers - scene.goal, axis=-1)  # (n, 2)
    order = np.argsort(near, axis=1, kind="stable")[:, int(round(rank))]
    man = scene.attackers[np.arange(len(order)), order]
    post = man + gap * unit(scene.goal - man)
    roll, steer = drive_to(scene, k, post, arrive=0.25, face=scene.ball)
    return roll, steer, 0.0 * roll
