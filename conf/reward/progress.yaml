# The paper's shaping plus two progress terms (rewards/terms.py), gated so they guide the pass:
# attacker 1 (who starts without the ball in Env 3) is paid for closing on the ball until its
# first touch; the ball's progress towards the goal is paid once both attackers have touched.
# Distances are metres per step, so a ball carried from x = 2 to the goal pays about 5 in all.
name: progress
terms:
  goal_after_all_touched: {weight: 10.0}
  first_touch: {weight: 1.0}
  second_touch: {weight: 1.0}
  ball_approach: {weight: 1.0, gate: until_touched, attackers: 1}
  ball_progress: {weight: 1.0, gate: all_touched}
