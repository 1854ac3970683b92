"""Reward terms: each a small named function of one step's events.

A term returns one value per environment (the attackers share a team reward).
`kind` says whether it belongs to the task (extrinsic) or is there to guide
learning (shaping); results report the two sums separately.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Tuple

import numpy as np

from envs.events import Events


@dataclass(frozen=True)
class Term:
    name: str
    kind: str  # "extrinsic" or "shaping"
    needs: Tuple[str, ...]  # event names read
    fn: Callable[[Events], np.ndarray]
    doc: str


TERMS: Dict[str, Term] = {}


def term(name: str, kind: str, needs: Tuple[str, ...], doc: str):
    def register(fn):
        TERMS[name] = Term(name, kind, needs, fn, doc)
        return fn
    return register


def _touched_counts(ev: Events):
    after = ev.touched.sum(axis=1)
    return after - ev.first_touch_by.sum(axis=1), after


@term("goal", "extrinsic", ("goal",), "the attackers scored")
def _goal(ev):
    return ev.goal.astype(float)


@term("goal_after_all_touched", "extrinsic", ("goal", "touched"),
      "the attackers scored after every attacker touched the ball (paper: +10)")
def _goal_after_all_touched(ev):
    return (ev.goal & ev.touched.all(axis=1)).astype(float)


@term("success", "extrinsic", ("success",), "the scenario's success rule held")
def _success(ev):
    return ev.success.astype(float)


@term("first_touch", "shaping", ("touched", "first_touch_by"),
      "the first time any attacker touches the ball in the episode (paper: +1)")
def _first_touch(ev):
    before, after = _touched_counts(ev)
    return ((before == 0) & (after >= 1)).astype(float)


@term("second_touch", "shaping", ("touched", "first_touch_by"),
      "the first time the other attacker touches the ball after the first (paper: +1)")
def _second_touch(ev):
    before, after = _touched_counts(ev)
    return ((before < 2) & (after >= 2)).astype(float)


@term("own_goal", "extrinsic", ("own_goal",), "the ball went into the attackers' own goal")
def _own_goal(ev):
    return ev.own_goal.astype(float)


@term("ball_out", "shaping", ("ball_out",), "the ball left the field")
def _ball_out(ev):
    return ev.ball_out.astype(float)


@term("step", "shaping", (), "every control step (a negative weight is a time cost)")
def _step(ev):
    return np.ones(len(ev.done))
