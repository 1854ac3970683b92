"""Scripted defenders: a registered policy per defender slot, acting from the physics state.

A policy is one small function in its own module, registered with `@opponent` (opponents/
registry.py) and its options; `env.opponents` names one for every defender or one per slot,
`env.opponent_speed` scales their roll and steer (0: cones, 1: full speed). `Team` (team.py)
turns a step's Scene (scene.py, built by each backend from MuJoCo's arrays) into the defenders'
actions for every environment of a batch. `learn` and `saved` are not scripted: a second
learner plays those defenders (opponents/learn.py), or a finished run's (opponents/saved.py).
"""
from opponents.registry import OPPONENTS, Opponent, Slot, label, opponent, resolve
from opponents.scene import Scene
from opponents.team import Team
from opponents import still, chase, keeper, mark, learn, saved  # noqa: F401,E402  (they register themselves; still first)

__all__ = ["OPPONENTS", "Opponent", "Scene", "Slot", "Team", "label", "opponent", "resolve"]
