# PPO for the attackers (agents/ppo.py); with centralized_critic: true it is MAPPO.
# Sources: CleanRL ppo_continuous_action.py (C), the MAPPO paper, Yu et al. 2022,
# "The Surprising Effectiveness of PPO in Cooperative Multi-Agent Games" (M), or ours (S).
name: ppo
actor_hidden: [128, 128]   # S: CleanRL has 64x64; 128x128 reached 25% on Env 3 / 0 defenders at 1M steps
critic_hidden: [128, 128]  # S: as the actor
activation: tanh           # C  (tanh | relu)
shared_policy: true        # M: parameter sharing between homogeneous agents; false: one network each
centralized_critic: false  # M: true = MAPPO (the critic sees every attacker's observation, own first)
rollout_steps: 128         # C: num_steps 128 per env in the Atari/vector setting (T); x N envs x 2 attackers
epochs: 4                  # S: C has 10, M 5-15; with rewards that ignore the actions 8 epochs (and ent_coef
                           #    0.01) let the std drift 0.600 -> 0.589 in 24 updates, 4 held it at 0.596-0.607
minibatches: 8             # C: 32 for 2048 samples; 8 gives 1024 env-steps per minibatch here
lr: 3.0e-4                 # C
lr_anneal_steps: 0         # C anneals to 0 over the run; here: env steps to anneal over, 0 = constant
gamma: 0.99                # C; also the paper's discount
gae_lambda: 0.95           # C, M
clip_coef: 0.2             # C, M (M: <= 0.2)
clip_value: true           # C (clip_vloss); M: value clipping with the same epsilon
ent_coef: 0.01             # M; S: with 0 (C) and rewards that ignore the actions the std fell 0.600 -> 0.551-0.556
                           #    in 24 updates (3 seeds; tests/test_agents.py's probe), with 0.01 and 4 epochs it held
vf_coef: 0.5               # C
max_grad_norm: 0.5         # C; over every trained parameter
target_kl: null            # C: off; a number stops an update's epochs early
normalize_advantage: true  # C, M (per minibatch)
normalize_obs: true        # C: running mean/std, clipped at 10
obs_norm: slots            # S: slots = flags unscaled, defender slots from present rows only (README); plain = before
normalize_reward: true     # C: divide by the running std of the discounted return
value_norm: false          # M: normalise the critic's targets (running mean/std)
init_std: 0.6              # S: CleanRL starts at 1.0, which with clip grew to 2.4 here (bang-bang, no learning)
squash: tanh               # S: CleanRL clips; on Env 3 / 0 defenders clip stayed at 1-4% over 3300 episodes,
                           #    tanh with std 0.6 rose to 11% at 1000 (then fell as the std collapsed to 0.2)
bootstrap_truncated: true  # S: at the time limit add gamma V(final obs) (CleanRL does not)
bf16: false                # S: bfloat16 autocast for update passes (this CPU has AMX)
