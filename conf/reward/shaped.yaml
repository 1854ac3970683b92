# The paper's shaping: +10 for a goal after both attackers touched, +1 first touch, +1 second.
name: shaped
terms:
  goal_after_all_touched: {weight: 10.0}
  first_touch: {weight: 1.0}
  second_touch: {weight: 1.0}
