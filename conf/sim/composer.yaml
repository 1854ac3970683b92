# dm_control composer, one environment after another: the slow reference implementation.
backend: composer
num_envs: 4
nthread: 1       # unused by composer
torch_threads: 1
stagger: true    # a new stage's first episodes start at random points of the time limit, not in lockstep
cross_cpu: false  # the cross-CPU mode: MKL_CBWR=COMPATIBLE, set here; needs agent.fused=true (docs/reference/run.md)
