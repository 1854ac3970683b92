"""Scenario configs with fixed start positions, for scripted episodes."""
from envs.config import EnvConfig, Region, StartConfig


def fixed(x, y, heading=0.0) -> Region:
    return Region(x=[x, x], y=[y, y], heading=[heading, heading])


def scripted_env(defenders=0, ball=(1.5, 0.0), a0=(0.0, 0.0, 0.0), a1=(-4.0, 3.0, 0.0),
                 success="goal_after_all_touched", time_limit=10.0, **kw) -> EnvConfig:
    """Attacker 0 at a0 facing the ball at `ball`; attacker 1 out of the way. The scripts
    count control steps of dm_control's 0.025 s unless a test sets control_timestep."""
    kw.setdefault("control_timestep", 0.025)
    return EnvConfig(name="scripted", defenders=defenders, success=success, time_limit=time_limit,
                     start=StartConfig(attackers=fixed(*a0), second_attacker=fixed(*a1),
                                       defenders=Region(x=[3.5, 5.0], y=[-2.0, 2.0], heading=[3.0, 3.2]),
                                       ball=fixed(*ball), min_separation=1.6), **kw)


# BoxHead's roll actuator drives it backwards for +1: -1 rolls it forwards.
FORWARD = (-1.0, 0.0, 0.0)
