# approach-grasp-budget.yml's DAPG (PPO on ApproachGrasp-v3, the FM2 features, the dense reward, 61,440
# environment steps) with DART's demonstrations in place of the expert's own: the 200 episodes of the best
# behaviour cloning (approach-grasp-dart200.yml: noise 0.1, no grasp-to-lift wait, the same seeds), so the RL
# starts from the clone that reaches IQM 0.86 alone; five training seeds. fm2gym report pairs it with PPO from
# scratch at the same budget (approach-grasp-budget) and with BC alone (approach-grasp-dart200).
# dapgdart200 runs PPO at ppo.yml's settings after the cloning; dapgdart200gentle at a tenth of its learning
# rate (3e-5) with its exploration's standard deviation started at e^-2 (0.14 in action units, not 1), chosen on
# the tuning seeds (300000-300019, training seed 0, one run each: scripts/diagnose_dapg.py --steps N
# --hyperparams '{"learning_rate": 3e-5, "policy_kwargs": "dict(net_arch=[256, 256], log_std_init=-2)"}').
# The clone alone succeeded 0.60 there; after 20,480 steps of PPO at ppo.yml's settings 0.10, with the smaller
# deviation 0.45, with both changes 0.75, with the smaller deviation and an undecaying BC term (bc_decay 1,
# bc_steps 50) 0.75; after 61,440 steps both changes 0.80, the smaller deviation with the undecaying term 0.45.
# About 10-15 min a trial on one core here (5-10 of them the demonstrations):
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
  dapgdart200gentle:
    dapg: {demos: 200, noise: 0.1, settle: 0}
    learning_rate: !!float 3e-5
    policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-2)"
