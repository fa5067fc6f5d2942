# PPO on GraspDense-v1 with the FM2 features at two other settings than baselines/hyperparams/ppo.yml's, for
# success per wall-clock hour: a smaller network (less learner time a step: 21-27% of a PPO step is the
# learner's, BENCHMARKS.md's training throughput) and half the epochs per update. Pooled with grasp-features,
# whose features=fm2 trials are the shipped setting:
#   fm2gym sweep baselines/sweeps/grasp-settings.yml --out docs/results/sweeps
#   fm2gym report docs/results/sweeps/grasp-features docs/results/sweeps/grasp-settings --out docs/results/sweeps/grasp-hp
name: grasp-settings
algo: ppo
env: fm2gym/GraspDense-v1
features: fm2
reward_type: dense
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
settings:
  net64: {policy_kwargs: "dict(net_arch=[64, 64])"}
  epochs5: {n_epochs: 5}
