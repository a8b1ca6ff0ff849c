# The headline study's arm A (studies/headline/PROTOCOL.md): the four MADDPG-family learners and
# PS-PPO over 10 training seeds at one budget, the heuristics on the same 20 test episodes,
# auv_search_v2 at today's defaults. Arm C, the rounding control, is the ablation variant below.
#
#   python studies/headline/run.py            # every run of the protocol, in its order, two at a time
#
# `--configfile` merges over config/config.yaml (nested dicts key by key, lists replace), so this
# file restates every key config.yaml sets.
name: headline
study: headline      # arm B (paper_text.yaml) is an overlay on this file
methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo, lawnmower, formation, greedy, random]
train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sweep_seeds: []
eval_episodes: 20      # the test episodes every policy is scored on
threads: 1
checkpoint_every: 5
batch_seeds: false
gif: false
evaluate_best: true    # the best-on-validation policy is scored too (reported, never decided on)
scenario: {}           # auv_search_v2, the paper's default scenario
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
learner:               # the budget study's fifth row (studies/budget/budget.yaml + studies/budget/budget_lr_slowavg.yaml)
  episodes: 200
  warmup_episodes: 5
  batch_size: 128
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 10
  eval_episodes: 10    # periodic evaluation on 10 validation episodes (Figure 5, the best policy)
  noise_final: 0.2     # exploration noise 0.5 -> 0.1 of the turn limit
  lr_final: 0.1        # both learning rates 1e-3 -> 1e-4
  policy_average: 0.0003  # deployed: a moving average of the actor over about 33 episodes
ppo:
  episodes: 200        # the learners' 100,000 environment steps
  n_steps: 500
  batch_size: 500
  n_epochs: 5
  eval_interval: 10
  eval_episodes: 10
sensitivity:
  methods: []
  sweeps: []
ablations:
  # arm C, the rounding control: the same function, its convolutions as one grouped call
  - {name: per_cmaddpg_grouped, method: per_cmaddpg, learner: {conv_apart: false}}
