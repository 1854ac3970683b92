"""The opponent registry, and an env config's `opponents` resolved into one Slot per defender.

    env.opponents: chase                        # every defender
    env.opponents: [keeper, chase]              # one per defender slot (slot 0 first)
    env.opponents: [{name: chase, speed: 0.5, lead: 0.5}, keeper]
    env.opponent_speed: 0.5                     # the speed of every entry that sets none

Options are declared where the policy is registered, as reward terms' are: name -> (default,
(low, high)). Every policy has `speed` (null: env.opponent_speed) and `noise` (the std of
Gaussian noise on its roll and steer, drawn per environment from its own seeded stream).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Tuple

from config_error import ConfigError

COMMON = {"speed": (None, (0.0, 1.0)), "noise": (0.0, (0.0, 1.0))}


@dataclass(frozen=True)
class Opponent:
    name: str
    fn: Callable  # fn(scene, slot index, **options) -> (roll, steer, kick), arrays over environments
    doc: str
    options: Dict[str, Tuple[Any, Tuple[float, float]]] = field(default_factory=dict)
    moves: bool = True  # false: zero actions, so the backends skip it (still)
    learned: bool = False  # true: run.py plays it from the defenders' observations (learn, saved); fn is never called


OPPONENTS: Dict[str, Opponent] = {}


def opponent(name: str, doc: str, moves: bool = True, learned: bool = False, **options):
    """Register fn(scene, k, **options) as opponent `name`; options: key=(default, (low, high))."""
    def register(fn):
        OPPONENTS[name] = Opponent(name, fn, doc, {**COMMON, **options}, moves, learned)
        return fn
    return register


@dataclass(frozen=True)
class Slot:
    """One defender slot's policy, resolved: its name and every option's value."""
    name: str
    options: Tuple[Tuple[str, float], ...]

    @property
    def opts(self) -> dict:
        return dict(self.options)

    @property
    def moves(self) -> bool:
        return OPPONENTS[self.name].learned or (OPPONENTS[self.name].moves and self.opts["speed"] > 0)

    @property
    def learned(self) -> bool:
        return OPPONENTS[self.name].learned


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float))


def _slot(entry, speed: float, where: str) -> Slot:
    if hasattr(entry, "items"):
        given = dict(entry.items())
        name = given.pop("name", None)
    else:
        name, given = entry, {}
    if not isinstance(name, str) or name not in OPPONENTS:
        raise ConfigError(f"{where}={name!r}: unknown opponent; registered: {', '.join(OPPONENTS)}")
    values = read_options(OPPONENTS[name].options, given, where, f"opponent {name!r}", speed=speed)
    return Slot(name, tuple(sorted(values.items())))


def read_options(allowed: dict, given: dict, where: str, what: str, **defaults) -> dict:
    """Every declared option's value: `given`'s (checked against its range), else `defaults`'
    or the declared default. ConfigError names a key `what` lacks or a value out of range."""
    values = {k: default for k, (default, _) in allowed.items()} | defaults
    for key, value in given.items():
        if key not in allowed:
            raise ConfigError(f"{where}.{key}: not an option of {what}; its options: name, {', '.join(allowed)}")
        low, high = allowed[key][1]
        if not _number(value) or not low <= value <= high:
            raise ConfigError(f"{where}.{key}={value!r}: must be a number in [{low:g}, {high:g}]")
        values[key] = float(value)
    return values


def resolve(opponents, speed, defenders: int, max_defenders: int, where: str = "env") -> Tuple[Slot, ...]:
    """One Slot per present defender (slot 0 first); ConfigError names the first bad value."""
    if not _number(speed) or not 0.0 <= speed <= 1.0:
        raise ConfigError(f"{where}.opponent_speed={speed!r}: must be a number in [0, 1] "
                          "(0: motionless, 1: full speed)")
    if isinstance(opponents, (list, tuple)) or (hasattr(opponents, "__len__") and not isinstance(opponents, str)
                                                and not hasattr(opponents, "items")):
        entries = list(opponents)
        if len(entries) > max_defenders:
            raise ConfigError(f"{where}.opponents has {len(entries)} entries and there are {max_defenders} "
                              f"defender slots (env.max_defenders): give one name for all, or one per slot")
        if len(entries) < defenders:
            raise ConfigError(f"{where}.opponents has {len(entries)} entries for {defenders} defenders: "
                              "give one name for all, or one per defender slot")
        slots = [_slot(e, float(speed), f"{where}.opponents[{k}]") for k, e in enumerate(entries)]
    else:
        slots = [_slot(opponents, float(speed), f"{where}.opponents")] * max(defenders, 1)
    return tuple(slots[:defenders])


def label(slots: Tuple[Slot, ...]) -> str:
    """A short name for a set of defenders, e.g. 'keeper+chase@1' or 'still'."""
    if not slots or not any(s.moves for s in slots):
        return "still"
    if all(s.learned for s in slots):  # learn or saved: played from the defenders' own observations
        return slots[0].name
    speeds = {s.opts["speed"] for s in slots}
    names = slots[0].name if len({s.name for s in slots}) == 1 else "+".join(s.name for s in slots)
    return f"{names}@{speeds.pop():g}" if len(speeds) == 1 else "+".join(f"{s.name}@{s.opts['speed']:g}" for s in slots)
