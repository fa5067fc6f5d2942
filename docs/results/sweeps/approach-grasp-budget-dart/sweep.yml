name: approach-grasp-budget-dart
algo: ppo
env: fm2gym/ApproachGrasp-v3
features: fm2
reward_type: dense
seed:
- 0
- 1
- 2
- 3
- 4
n_timesteps: 61440
eval_episodes: 30
eval_freq: 20480
curve_episodes: 10
settings:
  dapgdart200:
    dapg:
      demos: 200
      noise: 0.1
      settle: 0
  dapgdart200gentle:
    dapg:
      demos: 200
      noise: 0.1
      settle: 0
    learning_rate: 3.0e-05
    policy_kwargs: dict(net_arch=[256, 256], log_std_init=-2)
