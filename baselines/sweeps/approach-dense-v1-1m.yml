# PPO on ApproachDense-v1 at baselines/hyperparams/ppo.yml's settings, with and without the FM2 features, five
# training seeds each, 1,000,000 steps a trial: approach-dense-v1.yml's 500,000 left the features' first three
# seeds at 0.83-0.87 on the held-out seeds, their evaluation success flat from 150,000 steps at 0.8-1.0:
#   fm2gym sweep baselines/sweeps/approach-dense-v1-1m.yml --out docs/results/sweeps
name: approach-dense-v1-1m
algo: ppo
env: fm2gym/ApproachDense-v1
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 1000000
eval_episodes: 30
eval_freq: 100000
curve_episodes: 10
