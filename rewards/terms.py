"""Reward terms: each a small named function of one step's events.

A term returns one value per environment (the attackers share a team reward).
`kind` says whether it belongs to the task (extrinsic) or is there to guide
learning (shaping); results report the two sums separately.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Tuple

import numpy as np

from envs.events import Events


@dataclass(frozen=True)
class Term:
    name: str
    kind: str  # "extrinsic" or "shaping"
    needs: Tuple[str, ...]  # event names read
    fn: Callable[..., np.ndarray]  # fn(events, **options)
    doc: str
    # option -> (default, allowed values or None for any number); set beside the weight:
    # reward.terms.ball_progress.gate=all_touched
    options: Dict[str, Tuple[Any, Any]] = field(default_factory=dict)


TERMS: Dict[str, Term] = {}


def term(name: str, kind: str, needs: Tuple[str, ...], doc: str, **options):
    def register(fn):
        TERMS[name] = Term(name, kind, needs, fn, doc, options)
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


# --- progress shaping: continuous quantities the backends measure (envs/events.py) -----------
# form=difference pays phi(s') - phi(s) with phi = -distance (metres gained this step);
# form=potential pays gamma phi(s') - phi(s) with phi(terminal) = 0 (Ng et al. 1999), which
# leaves the optimal policy unchanged when ungated. A gate multiplies the payment by 0 or 1.
FORMS = ("difference", "potential")


def _progress(before, after, ev, form, gamma):
    if form == "difference":
        return before - after
    phi_after = np.where(ev.terminated[:, None] if after.ndim == 2 else ev.terminated, 0.0, -after)
    return gamma * phi_after + before


@term("ball_progress", "shaping", ("ball_goal_distance", "ball_goal_distance_before", "touched"),
      "metres the ball moved towards the opponents' goal this step",
      gate=("none", ("none", "all_touched")), form=("difference", FORMS), gamma=(0.99, None))
def _ball_progress(ev, gate, form, gamma):
    paid = _progress(ev.ball_goal_distance_before, ev.ball_goal_distance, ev, form, gamma)
    if gate == "all_touched":  # paid once every attacker has touched, this step included
        paid = paid * ev.touched.all(axis=1)
    return paid


@term("ball_approach", "shaping", ("ball_distance", "ball_distance_before", "first_touch_by", "touched"),
      "metres the attackers came closer to the ball this step (summed over `attackers`)",
      gate=("none", ("none", "until_touched")), form=("difference", FORMS), gamma=(0.99, None),
      attackers=("all", ("all", "0", "1")))
def _ball_approach(ev, gate, form, gamma, attackers):
    paid = _progress(ev.ball_distance_before, ev.ball_distance, ev, form, gamma)
    if gate == "until_touched":  # each attacker's share stops after its first touch (which is paid)
        paid = paid * ~(ev.touched & ~ev.first_touch_by)
    if attackers != "all":
        paid = paid[:, [int(attackers)]]
    return paid.sum(axis=1)


@term("solo_goal", "shaping", ("goal", "touched"),
      "the attackers scored before every attacker touched the ball (use a negative weight)")
def _solo_goal(ev):
    return (ev.goal & ~ev.touched.all(axis=1)).astype(float)
