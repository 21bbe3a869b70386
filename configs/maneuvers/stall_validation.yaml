# Held-out maneuvers for free-run validation in the stall range: pitch, a Schroeder sweep and a
# plunge (a validation set of pitch only let the kept model lose on plunge).
maneuvers:
  - {name: stall_val_pitch_2hz, spec: "harmonic-pitch:alpha0_deg=11,amp_deg=7,freq_hz=2,duration_s=1.5"}
  - {name: stall_val_schroeder, spec: "schroeder-pitch:alpha0_deg=9,amp_deg=6,n_freq=6,period_s=1,duration_s=2"}
  - {name: stall_val_plunge_3hz, spec: "harmonic-plunge:alpha0_deg=11,amp_m=0.25,freq_hz=3,duration_s=1.5"}
