# a run config whose lag order is not a number
name: bad-value
model:
  n_lags: four
