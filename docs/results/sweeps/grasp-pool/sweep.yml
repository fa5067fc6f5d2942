name: grasp-pool
algo: ppo
env: fm2gym/GraspDense-v2
features: fm2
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
  fresh: {}
  pool200:
    env_kwargs:
      scene_pool: 200
