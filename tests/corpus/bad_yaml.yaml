# a run config with an unclosed bracket on line 4
name: broken
model:
  n_lags: [4
  n_centers: 16
