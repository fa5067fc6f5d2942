name: approach-grasp-budget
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
  scratch: {}
  dapg25:
    dapg:
      demos: 25
