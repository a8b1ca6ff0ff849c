# Which learner budget the default report can afford: the default config's 40
# episodes at 5 seeds over every sweep point do not fit 2 h 30 min on 2 cores at
# update_every 5 / batch 128 (`auv-bench cost --measured results/budget
# --config config/config.yaml`; README.md, "The default report's budget"). Two cheaper
# updates are weighed against it on PER-CMADDPG (the sweeps' learner and the dearest), five
# seeds, every number on the **validation** seeds (evaluate_on: validation): the choice this
# study makes never sees the test seeds the default report is scored on.
#
#   snakemake --cores 2 --configfile studies/budget_fit/budget_fit.yaml
#
# `--configfile` merges over config/config.yaml (nested dicts key by key, lists replace), so
# this file restates every key config.yaml sets.
name: budget_fit
study: budget_fit
methods: [per_cmaddpg, lawnmower, random]
train_seeds: [0, 1, 2, 3, 4]
sweep_seeds: []     # every scenario trains train_seeds (config.yaml's sweep_seeds would merge in)
eval_episodes: 10
evaluate_on: validation
threads: 1
checkpoint_every: 5
batch_seeds: false
gif: false
scenario: {target_reflection: rounding}   # auv_search_v1's targets, as this study's committed runs had (benchmark.auv_search_v2)
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
learner:
  episodes: 40
  warmup_episodes: 5
  batch_size: 128
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 5
  eval_episodes: 5
  noise_final: 0.2      # the budget study's schedule (studies/budget/budget.yaml)
ablations:
  - {name: per_cmaddpg_update10, method: per_cmaddpg, learner: {update_every: 10}}   # half the updates
  - {name: per_cmaddpg_batch64, method: per_cmaddpg, learner: {batch_size: 64}}     # half the samples per update
ppo:
  episodes: 1
sensitivity:
  methods: []
  sweeps: []
