name: grasp-settings
algo: ppo
env: fm2gym/GraspDense-v1
features: fm2
reward_type: dense
seed:
- 0
- 1
- 2
- 3
- 4
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
settings:
  net64:
    policy_kwargs: dict(net_arch=[64, 64])
  epochs5:
    n_epochs: 5
