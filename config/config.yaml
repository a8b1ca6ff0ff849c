# The default run of `snakemake --cores 2`: every learner on the default scenario (the
# paper's Figure 5), PER-CMADDPG alone on the sweeps (its Tables 3-5), every heuristic on
# every scenario, at a reduced training budget, the same on every scenario (every point of
# a sweep, its centre included; one seed off the centre, sweep_seeds) and the same
# environment steps for every learned method (PS-PPO too). Periodic evaluations run on validation seeds; the report's numbers come from
# the test seeds. The report states plainly where the budget differs from the paper's
# (config/paper.yaml).
name: default
methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo, lawnmower, formation, greedy, random]
train_seeds: [0, 1, 2, 3, 4]   # five seeds: rliable's IQM and probability of improvement need them
sweep_seeds: [0]               # the sweeps' other points: one seed (as the paper's Tables 3-5 give one
                               # value), so the run fits 2 h 30 min on 2 cores of the slower CPU kind
                               # at the budget below (three seeds would take about 3 h on AMD EPYC AVX2:
                               # studies/reference/); those points' intervals, over one seed's
                               # test episodes, carry no claim
eval_episodes: 10
threads: 1
checkpoint_every: 5
gif: true
scenario: {}          # the paper's default scenario: 6 AUVs, 6 targets, 2 m/s, R_s 200 m, 500 steps
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [3, 6, 9]
  auv_speed: [1.0, 2.0, 3.0]
  sonar_radius: [100.0, 200.0, 300.0]
learner:              # every MADDPG-family method, on every scenario
  episodes: 40
  warmup_episodes: 5
  batch_size: 128       # 64 left PER-CMADDPG seed 0 at f1 0.37, 128 took it to 0.76 (studies/learning/)
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 5
  eval_episodes: 5      # each periodic evaluation: 5 validation episodes
  noise_final: 0.2      # exploration noise 0.5 -> 0.1 of the turn limit over training: the budget study's
                        # schedule (no collapse over 200 episodes) and budget_fit's (studies/budget/,
                        # studies/budget_fit/)
ppo:
  episodes: 40          # the learners' environment steps (40 x 500)
  n_steps: 500
  batch_size: 500
  n_epochs: 5
  eval_interval: 5      # PS-PPO's periodic evaluation, as the learners' (Figure 5)
  eval_episodes: 5
sensitivity:
  methods: [lawnmower, formation, greedy, random]
  sweeps:
    - {key: eta, values: [0.95, 0.99]}
    - {key: xi, values: [0.8, 0.95]}
    - {key: obs_size, values: [5, 9]}
    - {key: w_exploration, values: [5.0, 20.0]}
    - {key: start_margin, values: [0.0, 100.0]}
