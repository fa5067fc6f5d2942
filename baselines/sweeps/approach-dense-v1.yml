# PPO on ApproachDense-v1 at baselines/hyperparams/ppo.yml's settings, with and without the FM2 features,
# five training seeds each (approach-dense.yml is the same on v0, whose dense reward paid for fingertips on
# the object: its seed 3 with the features learned that and never approached):
#   fm2gym sweep baselines/sweeps/approach-dense-v1.yml --out docs/results/sweeps
name: approach-dense-v1
algo: ppo
env: fm2gym/ApproachDense-v1
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
