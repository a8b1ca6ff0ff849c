# The budget study's second row: studies/budget/budget.yaml with the learning rates falling
# linearly to a tenth of their start over training, beside the noise schedule. Run it as an
# overlay on the study, into its own results/budget_lr/ and reports/budget_lr/:
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml studies/budget/budget_lr.yaml
#
# Only what differs from studies/budget/budget.yaml is here (Snakemake merges nested keys one by one).
name: budget_lr
overlay_of: budget  # refused unless studies/budget/budget.yaml comes first
learner:
  lr_final: 0.1         # actor and critic learning rates 1e-3 -> 1e-4 over the learning steps
