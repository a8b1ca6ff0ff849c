# The regime study (studies/regime/PROTOCOL.md), arm G: PER-CMADDPG and MADDPG over the grids of
# fleet size, speed and sonar radius at the headline study's budget, 5 seeds at every point (the
# centre included, run again with its policies kept), the four heuristics at every point, every
# policy scored on 20 fresh test episodes (1_000_100 .. 1_000_119). The base config of the study:
# factorial.yaml, confirm.yaml and long.yaml are overlays on it.
#
#   python studies/regime/run.py          # every run of the protocol, in its order, two at a time
#
# `--configfile` merges over config/config.yaml (nested dicts key by key, lists replace), so this
# file restates every key config.yaml sets.
name: regime
study: regime
numerics: portable     # every x86-64 machine with AVX2 computes these runs' bits (docs/reproducibility.md)
methods: [per_cmaddpg, maddpg, lawnmower, formation, greedy, random]
train_seeds: [0, 1, 2, 3, 4]
sweep_seeds: []        # every point trains every seed
eval_episodes: 20      # the test episodes every policy is scored on ...
first_test_episode: 100  # ... seeds 1_000_100 .. 1_000_119, which no earlier run of the project met
threads: 1
checkpoint_every: 5
batch_seeds: false
gif: false
evaluate_best: true    # the best-on-validation policy is scored too (reported, never decided on)
scenario: {}           # auv_search_v2, the paper's default scenario
sweep_learners: [per_cmaddpg, maddpg]
sweeps:
  n_agents: [3, 6, 9]
  auv_speed: [1.0, 2.0, 3.0]
  sonar_radius: [100.0, 200.0, 300.0]
learner:               # the headline study's arm A (its budget study's fifth row)
  episodes: 200
  warmup_episodes: 5
  batch_size: 128
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 10
  eval_episodes: 10    # periodic evaluation on 10 validation episodes (curves, the best policy)
  noise_final: 0.2     # exploration noise 0.5 -> 0.1 of the turn limit
  lr_final: 0.1        # both learning rates 1e-3 -> 1e-4
  policy_average: 0.0003  # deployed: a moving average of the actor over about 33 episodes
ppo:
  episodes: 200
  n_steps: 500
  batch_size: 500
  n_epochs: 5
  eval_interval: 10
  eval_episodes: 10
sensitivity:
  methods: []
  sweeps: []
ablations: []
