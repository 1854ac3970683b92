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
epochs: 8                  # S: C has 10, M 5-15. Env 3 / 0 defenders at 0.1 s, 5000 episodes, 3 seeds: 8 epochs
                           #    and ent_coef 0 reached 0.66/0.59/0.44 evaluated (training 57% over the last 500);
                           #    4 epochs and 0.01, which hold the std when rewards ignore the actions, 0.44/0.56/0.38
                           #    (48%); 8 and 0.01 0.42/0.53 (43%) (README, "learners that learn")
minibatches: 8             # C: 32 for 2048 samples; 8 gives 1024 env-steps per minibatch here
lr: 3.0e-4                 # C
lr_anneal_steps: 0         # C anneals to 0 over the run; here: env steps to anneal over, 0 = constant
gamma: 0.99                # C; also the paper's discount
gae_lambda: 0.95           # C, M
clip_coef: 0.2             # C, M (M: <= 0.2)
clip_value: true           # C (clip_vloss); M: value clipping with the same epsilon
ent_coef: 0.0              # C; S: see epochs. With 0 and rewards that ignore the actions the std falls 0.600 -> 0.55
                           #    in 24 updates (tests/test_agents.py's probe); on the task it fell 0.60 -> 0.42 over
                           #    5000 episodes at 0.1 s (0.10-0.15 in the published 0.025 s runs)
vf_coef: 0.5               # C
max_grad_norm: 0.5         # C; over every trained parameter
target_kl: null            # C: off; a number stops an update's epochs early
normalize_advantage: true  # C, M (per minibatch)
normalize_obs: true        # C: running mean/std, clipped at 10
obs_norm: slots            # S: slots = flags unscaled, defender slots from present rows only (README); plain = before
normalize_reward: true     # C: divide by the running std of the discounted return
value_norm: false          # M: normalise the critic's targets (running mean/std)
init_std: 0.6              # S: CleanRL starts at 1.0, which with clip grew to 2.4 here (bang-bang, no learning)
min_std: 0.0               # S: a floor under the std (0: none), against the collapse seen on Env 3 (README)
squash: tanh               # S: CleanRL clips; on Env 3 / 0 defenders clip stayed at 1-4% over 3300 episodes,
                           #    tanh with std 0.6 rose to 11% at 1000 (then fell as the std collapsed to 0.2)
bootstrap_truncated: true  # S: at the time limit add gamma V(final obs) (CleanRL does not)
bf16: false                # S: bfloat16 autocast for update passes (this CPU has AMX)
fused: false               # S: Adam's fused kernel: exactly rounded square roots, not the CPU's approximate ones
                           #    (with MKL_CBWR=COMPATIBLE the cross-CPU mode: docs/reference/run.md)
