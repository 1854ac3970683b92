# Extrinsic only: +10 when the final target is achieved.
name: sparse
terms:
  goal_after_all_touched: {weight: 10.0}
