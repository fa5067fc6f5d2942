name: fivefinger-grasp-dapg
algo: ppo
env: fm2gym/FiveFingerGraspDense-v2
features:
- fm2
- none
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
  dapgdart100gentle:
    dapg:
      demos: 100
      noise: 0.1
    learning_rate: 3.0e-05
    policy_kwargs: dict(net_arch=[256, 256], log_std_init=-2)
