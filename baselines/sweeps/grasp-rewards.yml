# PPO on GraspDense-v1 with the FM2 features: the "fm2" shaped reward and the sparse one, against the dense
# reward of grasp-features.yml (the same settings; `fm2gym report` of both folders compares all three):
#   fm2gym sweep baselines/sweeps/grasp-rewards.yml --out docs/results/sweeps
name: grasp-rewards
algo: ppo
env: fm2gym/GraspDense-v1
features: fm2
reward_type: [fm2, sparse]
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
