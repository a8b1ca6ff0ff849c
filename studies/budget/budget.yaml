# The budget study: every MADDPG-family learner on the default scenario only, a
# long budget, periodic noise-free evaluation on validation seeds, and both the final and the
# best-on-validation policy scored on the test seeds (studies/budget/report.py writes budget.md), beside the
# lawnmower and random on the same test seeds.
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml
#
# `--configfile` merges over config/config.yaml (nested dicts key by key, lists replace), so
# this file restates every key config.yaml sets: sweep lists hold only the centre value (no
# sweep scenario) and the sensitivity study is emptied.
name: budget
study: budget       # the base of the rows in this folder (each an overlay: overlay_of)
methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, lawnmower, random]
train_seeds: [0, 1, 2]
sweep_seeds: []     # every scenario trains train_seeds (config.yaml's sweep_seeds would merge in)
eval_episodes: 20
threads: 1
checkpoint_every: 5
batch_seeds: false
gif: false
evaluate_best: true
scenario: {target_reflection: rounding}   # auv_search_v1's targets, as this study's committed runs had (benchmark.auv_search_v2)
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
learner:
  episodes: 200
  warmup_episodes: 5
  batch_size: 128
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 10
  eval_episodes: 10     # periodic evaluation on 10 validation seeds: the best-of-20 is less inflated by noise
  noise_final: 0.2      # exploration noise 0.5 -> 0.1 of the turn limit over training (README.md)
ppo:
  episodes: 1
sensitivity:
  methods: []
  sweeps: []
