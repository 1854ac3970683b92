"""What a scripted defender sees: the physics state of one control step's start, as arrays over
the environments of a batch (both backends build it from MuJoCo's own arrays)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Scene:
    ball: np.ndarray  # (n, 2) the ball's centre, world x/y (m)
    ball_vel: np.ndarray  # (n, 2) its velocity (m/s)
    defenders: np.ndarray  # (n, D, 2) each defender's root x/y
    drive: np.ndarray  # (n, D, 2) unit vector: where roll = +1 moves it (BoxHead rolls away from its face)
    velocity: np.ndarray  # (n, D, 2) each defender's velocity (m/s)
    turn_rate: np.ndarray  # (n, D) its yaw rate, counter-clockwise positive (rad/s)
    attackers: np.ndarray  # (n, 2, 2) the attackers' root x/y
    goal: np.ndarray  # (2,) the centre of the defenders' goal mouth (the attackers score there)

    @staticmethod
    def from_arrays(ball, ball_vel, root_pos, root_xmat, root_vel, steer_vel, attackers, goal) -> "Scene":
        """root_pos (n, D, 3), root_xmat (n, D, 9) of the defenders' root bodies; root_vel (n, D, 2)
        their root x/y slide joints' velocity; steer_vel (n, D) their steer joints' (about -z)."""
        forward = root_xmat[..., [0, 3]]  # the body's x axis in the world, its face
        return Scene(ball, ball_vel, root_pos[..., :2], -forward, root_vel, -steer_vel, attackers, goal)

    def take(self, rows: np.ndarray) -> "Scene":
        return Scene(self.ball[rows], self.ball_vel[rows], self.defenders[rows], self.drive[rows],
                     self.velocity[rows], self.turn_rate[rows], self.attackers[rows], self.goal)
