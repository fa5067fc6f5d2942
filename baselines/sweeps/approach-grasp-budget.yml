# PPO on ApproachGrasp-v3 (the whole task) with the FM2 features and the dense reward, from scratch and
# DAPG-style with 25 of the FM2 expert's episodes (baselines/dapg.py; the BC trials' episodes of each seed), at
# the environment-step budget of a DAgger trial (approach-grasp-dagger.yml: 8 rounds of 20 episodes, about
# 60,000 steps), five training seeds each: issue 33's demonstration-augmented methods against PPO from scratch at
# the same step budget (fm2gym report pairs the methods). About 10 min a trial on one core here:
#   fm2gym sweep baselines/sweeps/approach-grasp-budget.yml --out docs/results/sweeps
name: approach-grasp-budget
algo: ppo
env: fm2gym/ApproachGrasp-v3
features: fm2
reward_type: dense
seed: [0, 1, 2, 3, 4]
n_timesteps: 61440
eval_episodes: 30
eval_freq: 20480
curve_episodes: 10
settings:
  scratch: {}
  dapg25: {dapg: {demos: 25}}
