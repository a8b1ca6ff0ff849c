batch_seeds: false
carry:
- reports/reference/{name}
checkpoint_every: 5
eval_episodes: 20
evaluate_best: true
gif: false
learner:
  batch_size: 128
  buffer_capacity: 100000
  episodes: 200
  eval_episodes: 10
  eval_interval: 10
  lr_final: 0.1
  noise_final: 0.2
  policy_average: 0.0003
  update_every: 5
  warmup_episodes: 5
methods:
- maddpg
- cmaddpg
- per_cmaddpg
- per_maddpg
- lawnmower
- random
name: budget_lr_slowavg
ppo:
  batch_size: 500
  episodes: 1
  eval_episodes: 5
  eval_interval: 5
  n_epochs: 5
  n_steps: 500
scenario:
  target_reflection: rounding
sensitivity:
  methods: []
  sweeps: []
sweep_learners:
- per_cmaddpg
sweep_seeds: []
sweeps:
  auv_speed:
  - 2.0
  n_agents:
  - 6
  sonar_radius:
  - 200.0
threads: 1
train_seeds:
- 0
- 1
- 2
