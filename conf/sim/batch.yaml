# mujoco.batch: N environments stepped together in C (the fast path).
backend: batch
num_envs: 32     # environments stepped together; each finished episode is one training episode
nthread: 2       # MuJoCo threads across environments (this machine has 2 cores)
torch_threads: 1  # the learner's threads; more compete with MuJoCo's for the cores (measured: 1 is fastest)
stagger: true    # a new stage's first episodes start at random points of the time limit, not in lockstep
cross_cpu: false  # the cross-CPU mode: MKL_CBWR=COMPATIBLE, set here; needs agent.fused=true (docs/reference/run.md)
