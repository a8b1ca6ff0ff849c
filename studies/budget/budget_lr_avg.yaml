# A budget-study row: both stabilisers within the paper's method at once, the
# learning rates falling to a tenth (studies/budget/budget_lr.yaml) and the deployed policy a moving
# average of the actor's weights (studies/budget/budget_avg.yaml). The average leaves learning as it
# is, so the online actors retrace studies/budget/budget_lr.yaml's runs exactly; what the row adds is
# the averaged policy's evaluations. Run it as an overlay on the study, into its own
# results/budget_lr_avg/ and reports/budget_lr_avg/:
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml studies/budget/budget_lr_avg.yaml
#
# Only what differs from studies/budget/budget.yaml is here (Snakemake merges nested keys one by one).
name: budget_lr_avg
overlay_of: budget  # refused unless studies/budget/budget.yaml comes first
learner:
  lr_final: 0.1           # actor and critic learning rates 1e-3 -> 1e-4 over the learning steps
  policy_average: 0.001   # about 1000 updates: 10 episodes at an update every 5 steps, the evaluation interval
