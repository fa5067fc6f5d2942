# PPO on ApproachDense-v2 (the palm's FM2 feature leads to the pre-grasp pose) at baselines/hyperparams/ppo.yml's
# settings, with and without the FM2 features, five training seeds each, as approach-dense-v1.yml on v1 (whose
# palm feature led 5-7.5 cm above the pose, and whose mean actions came to rest 3-7 mm short of it):
#   fm2gym sweep baselines/sweeps/approach-dense-v2.yml --out docs/results/sweeps
name: approach-dense-v2
algo: ppo
env: fm2gym/ApproachDense-v2
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
