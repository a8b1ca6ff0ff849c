# A budget-study row: studies/budget/budget.yaml with the deployed policy a moving average
# of the actor's weights (learner.policy_average): learning is unchanged, the periodic
# evaluations and the saved policies read the average. Run it as an overlay on the study, into
# its own results/budget_avg/ and reports/budget_avg/:
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml studies/budget/budget_avg.yaml
#
# Only what differs from studies/budget/budget.yaml is here (Snakemake merges nested keys one by one).
name: budget_avg
overlay_of: budget  # refused unless studies/budget/budget.yaml comes first
learner:
  policy_average: 0.001   # about 1000 updates: 10 episodes at an update every 5 steps, the evaluation interval
