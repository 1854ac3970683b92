# dm_control composer, one environment after another: the slow reference implementation.
backend: composer
num_envs: 4
nthread: 1       # unused by composer
torch_threads: 1
