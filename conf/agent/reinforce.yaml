# The paper's learner: REINFORCE with a learned state-value baseline, Gaussian policy.
name: reinforce
policy_hidden: [810, 220, 60]
value_hidden: [810, 63, 5]
activation: tanh          # tanh | relu
gamma: 0.99               # the paper's "learning rate 0.99" is the discount
policy_optimizer: rmsprop # rmsprop | adam | sgd
value_optimizer: adam
policy_lr: 1.0e-4
value_lr: 1.0e-3
init_std: 0.6             # Gaussian standard deviation (before tanh) at the start
learn_std: true           # false: keep init_std fixed
shared_policy: true       # false: one policy and value network per attacker
normalize_obs: true       # running mean/std of observations before the networks
normalize_advantage: false # true: advantages scaled to mean 0, std 1 in each update
off_policy: none           # truncated_is: weight each step by min(1, pi_now / pi_acting) (see agents/reinforce.py)
episodes_per_update: 1    # update once this many episodes have ended (all of them in one batch)
max_grad_norm: 10.0
bf16: false               # bfloat16 autocast for the update's forward passes (AMX on this CPU)
