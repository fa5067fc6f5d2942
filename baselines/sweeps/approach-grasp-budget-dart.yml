# approach-grasp-budget.yml's DAPG (PPO on ApproachGrasp-v3, the FM2 features, the dense reward, 61,440
# environment steps) with DART's demonstrations in place of the expert's own: the 200 episodes of the best
# behaviour cloning (approach-grasp-dart200.yml: noise 0.1, no grasp-to-lift wait, the same seeds), so the RL
# starts from the clone that reaches IQM 0.86 alone; five training seeds. fm2gym report pairs it with PPO from
# scratch at the same budget (approach-grasp-budget) and with BC alone (approach-grasp-dart200). About 20 min a
# trial on one core here (10 of them the demonstrations):
#   fm2gym sweep baselines/sweeps/approach-grasp-budget-dart.yml --out docs/results/sweeps
name: approach-grasp-budget-dart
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
  dapgdart200: {dapg: {demos: 200, noise: 0.1, settle: 0}}
