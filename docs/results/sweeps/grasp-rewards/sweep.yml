name: grasp-rewards
algo: ppo
env: fm2gym/GraspDense-v1
features: fm2
reward_type:
- fm2
- sparse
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
