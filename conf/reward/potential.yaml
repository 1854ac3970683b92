# The paper's shaping plus potential-based progress terms (Ng et al. 1999): each pays
# gamma phi(s') - phi(s) with phi = -distance and phi(terminal) = 0, ungated, so they leave the
# optimal policy of the rest unchanged. gamma should match the agent's (both default to 0.99).
name: potential
terms:
  goal_after_all_touched: {weight: 10.0}
  first_touch: {weight: 1.0}
  second_touch: {weight: 1.0}
  ball_approach: {weight: 1.0, form: potential, gamma: 0.99}
  ball_progress: {weight: 1.0, form: potential, gamma: 0.99}
