name: approach-dense-shelf
algo: ppo
env: fm2gym/ApproachDense-v2
features:
- fm2
- none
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
hyperparams:
  env_kwargs:
    layout: shelf
    max_episode_steps: 240
