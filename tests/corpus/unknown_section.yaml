# a run config with a misspelled section (trainig for training)
name: typo
trainig:
  patience: 3
