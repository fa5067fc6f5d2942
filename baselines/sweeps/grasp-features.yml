# PPO on GraspDense-v1 at baselines/hyperparams/ppo.yml's settings, with and without the FM2 features, five
# training seeds each, 500,000 steps a trial (a tuning run, seed 100, was at 0.95 by 200,000):
#   fm2gym sweep baselines/sweeps/grasp-features.yml --out docs/results/sweeps
name: grasp-features
algo: ppo
env: fm2gym/GraspDense-v1
features: [fm2, none]
reward_type: dense
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
