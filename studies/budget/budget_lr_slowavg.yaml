# A budget-study row: the fourth row (studies/budget/budget_lr_avg.yaml: learning rates
# falling to a tenth, the deployed policy a moving average of the actor's weights) with an
# average three times as long: about 3,300 updates, 33 episodes at an update every 5 steps,
# where the fourth row's 0.001 spans one evaluation interval. Learning is the fourth row's (the
# average is read by nothing that learns), so on the same CPU kind its online actors retrace
# that row's runs exactly; what it changes is the policy evaluated. Why (log-rows-4-5.md, "The
# fourth and fifth rows"): in the fourth row PER-MADDPG's late evaluations scatter twice as much as its
# test episodes explain, a policy that still moves between evaluations.
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml studies/budget/budget_lr_slowavg.yaml
#
# Only what differs from studies/budget/budget.yaml is here (Snakemake merges nested keys one by one).
name: budget_lr_slowavg
overlay_of: budget  # refused unless studies/budget/budget.yaml comes first
learner:
  lr_final: 0.1            # as the fourth row
  policy_average: 0.0003   # about 3,300 updates: 33 episodes at an update every 5 steps
