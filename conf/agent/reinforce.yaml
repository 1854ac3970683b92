# The paper's learner: REINFORCE with a learned state-value baseline, Gaussian policy.
# Fixed by the paper: the networks, gamma, RMSProp (policy) and Adam (value), an update at
# episode end from the stored history. The paper leaves the rest unstated; the values below
# were chosen on Env 3's first stage (0 defenders, 1500 episodes, shaped, seed 0), where the
# shipped choices (1 episode per update, raw advantages, std 0.6, no correction) stayed at
# 0-3% success: see the README's "Why the paper's learner did not learn".
name: reinforce
policy_hidden: [810, 220, 60]
value_hidden: [810, 63, 5]
activation: tanh          # tanh | relu
gamma: 0.99               # the paper's "learning rate 0.99" is the discount
policy_optimizer: rmsprop # rmsprop | adam | sgd
value_optimizer: adam
policy_lr: 1.0e-4         # 3e-4 did worse (5% vs 9-19% at 1500 episodes); 1e-3 did not learn
value_lr: 1.0e-3
init_std: 1.0             # Gaussian std before tanh at the start (0.6 shipped); RMSProp at 1e-4 hardly moves it
orthogonal_init: false    # true: orthogonal weights, policy output gain 0.01 (CleanRL): unbiased first policy
learn_std: true           # false: keep init_std fixed
shared_policy: true       # false: one policy and value network per attacker
normalize_obs: true       # running mean/std of observations before the networks
obs_norm: slots            # S: slots = flags unscaled, defender slots from present rows only (README); plain = before
normalize_advantage: true # advantages scaled to mean 0, std 1 in each update (false shipped)
off_policy: truncated_is  # none | truncated_is: weight each step by min(1, pi_now / pi_acting), since
                          # with N environments an episode's early steps were taken by older policies
episodes_per_update: 16   # update once this many episodes have ended, from all of them (1 shipped, then 4; 4 collapsed on Env 1)
max_grad_norm: 10.0
bf16: false               # bfloat16 autocast for the update's forward passes (AMX on this CPU)
fused: false              # fused Adam/SGD (no RMSprop: set both optimizers to adam or sgd): exactly rounded
                          # square roots, not the CPU's approximate ones (docs/reference/agent.md)
