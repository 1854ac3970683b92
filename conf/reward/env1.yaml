# Environment 1's extrinsic reward: +10 for any goal by the attackers.
name: env1
terms:
  goal: {weight: 10.0}
