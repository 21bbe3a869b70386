# a run config with a misspelled key (n_center for n_centers)
name: typo
model:
  n_center: 16
