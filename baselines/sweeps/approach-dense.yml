# PPO on ApproachDense-v0 at baselines/hyperparams/ppo.yml's settings, with and without the FM2 features,
# five training seeds each: fm2gym sweep baselines/sweeps/approach-dense.yml --out docs/results/sweeps
# Stopped after 7 trials (features seeds 0-3, none seeds 0-2), superseded by approach-dense-v1.yml: v0's dense
# reward paid +0.1 a step per fingertip on the object, and the features' seed 3 learned to collect that.
name: approach-dense
algo: ppo
env: fm2gym/ApproachDense-v0
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
