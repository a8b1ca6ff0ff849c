# A budget-study arm for issue 22: the fifth row (studies/budget/budget_lr_slowavg.yaml) with the pose
# folded (`pose_input: folded`: the pose planes' exact function computed from the four pose
# numbers, rounded differently), for PER-CMADDPG alone. It asks whether the faster option's
# learning holds past the peak over the study's 200 episodes, beside the fifth row's planes
# (studies/budget/historical_v1/budget_lr_slowavg). The three seeds share one learner (batch_seeds), which
# is how the option was measured at the default budget; the fifth row trained them apart.
#
#   snakemake --cores 1 --configfile studies/budget/budget.yaml studies/budget/budget_lr_slowavg_folded.yaml
#
# Only what differs from studies/budget/budget.yaml is here (Snakemake merges nested keys one by one).
name: budget_lr_slowavg_folded
overlay_of: budget  # refused unless studies/budget/budget.yaml comes first
methods: [per_cmaddpg, random]
batch_seeds: true
learner:
  lr_final: 0.1            # as the fifth row
  policy_average: 0.0003   # as the fifth row
  pose_input: folded
