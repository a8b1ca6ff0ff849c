# The headline study's arm B (studies/headline/PROTOCOL.md): PER-CMADDPG and MADDPG with every
# departure of arm A set back to the paper's text, the budget excepted (an update every 5 steps,
# as arm A: an update every step costs five times as much). An overlay: it is read only on top
# of studies/headline/config.yaml.
#
#   snakemake --cores 2 --configfile studies/headline/config.yaml studies/headline/paper_text.yaml ...
name: headline_paper_text
overlay_of: headline  # refused unless studies/headline/config.yaml comes first
methods: [per_cmaddpg, maddpg, lawnmower, random]
train_seeds: [0, 1, 2, 3, 4]
scenario:
  sensor_model: exponential   # Eqs. 4-6: P_D(d) = exp(-d / R_s)
  obs_pose: false             # the four maps of Section 4.3 only
  start_margin: 0.0           # start on the edge
  w_collision: 5.0            # the penalty weights w4, w5
  w_boundary: 5.0
learner:
  noise_std: 0.1              # exploration noise 0.1 of the turn limit, constant
  noise_final: 1.0
  critic_reads_obs: false     # the critic on the global state alone (Section 4.6)
  policy_reg: 0.0             # no policy regulariser
  grad_clip: 0.0              # no gradient clipping
  lr_final: 1.0               # constant learning rates
  policy_average: 0.0         # the actor itself is deployed
ablations: []
