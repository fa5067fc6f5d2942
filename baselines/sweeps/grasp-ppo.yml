# PPO on Grasp-v0 at baselines/hyperparams/ppo.yml's settings: the FM2 features against none, and the
# "fm2" shaped reward against the dense one, five training seeds each, 1M steps a trial:
#   fm2gym sweep baselines/sweeps/grasp-ppo.yml --out docs/results/sweeps
name: grasp-ppo
algo: ppo
env: fm2gym/Grasp-v0
features: [fm2, none]
reward_type: [dense, fm2]
seed: [0, 1, 2, 3, 4]
n_timesteps: 1000000
eval_episodes: 30
eval_freq: 100000
curve_episodes: 10
