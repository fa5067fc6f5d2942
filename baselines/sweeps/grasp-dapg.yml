# PPO on GraspDense-v2 (issue 33's newest Grasp, which no constant action solves) started from behaviour cloning
# of the FM2 expert's DART demonstrations (the dapg hyperparameter: 100 episodes, noise 0.1, the expert's own
# wait), with and without the FM2 features, five training seeds each, 61,440 environment steps a trial (the
# demonstrations' steps not counted; run.json's demo_steps). The PPO settings are approach-grasp-budget-dart.yml's
# dapgdart200gentle (a tenth of ppo.yml's learning rate, exploration started at e^-2), which keeps the clone
# there. Chosen on the tuning seeds (300000-300019; training seed 0, one run:
# scripts/diagnose_dapg.py --env fm2gym/GraspDense-v2 --demos 100 --noise 0.1 --settle -1 --steps 20480
# --hyperparams '{"learning_rate": 3e-5, "policy_kwargs": "dict(net_arch=[256, 256], log_std_init=-2)"}'):
# the clone alone 0.70, after 20,480 steps of PPO 0.75. PPO from scratch at ppo.yml's settings reached 0.13
# [0.08, 0.42] after 500k steps (grasp-pool.yml, fresh). About 10 min a trial on one core here:
#   fm2gym sweep baselines/sweeps/grasp-dapg.yml --out docs/results/sweeps
name: grasp-dapg
algo: ppo
env: fm2gym/GraspDense-v2
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 61440
eval_episodes: 30
eval_freq: 20480
curve_episodes: 10
settings:
  dapgdart100gentle:
    dapg: {demos: 100, noise: 0.1}
    learning_rate: !!float 3e-5
    policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-2)"
