# Held-out motions of the stall range (issue 15's generalisation set), never trained or validated on:
# other mean angles, amplitudes and rates than the training maneuvers, a plunge, a Schroeder sweep,
# a pitch + plunge mix, a ramp to 20 deg, and a pitch frequency (10 Hz) above that of every training
# chirp (6 Hz in stall_training.yaml, 8 Hz in stall_training_wide.yaml).
maneuvers:
  - {name: stall_gen_pitch_1p5hz, spec: "harmonic-pitch:alpha0_deg=12,amp_deg=7,freq_hz=1.5,duration_s=2"}
  - {name: stall_gen_pitch_deep, spec: "harmonic-pitch:alpha0_deg=8,amp_deg=10,freq_hz=2.5,duration_s=2"}
  - {name: stall_gen_plunge_4hz, spec: "harmonic-plunge:alpha0_deg=11,amp_m=0.3,freq_hz=4,duration_s=1.5"}
  - {name: stall_gen_schroeder, spec: "schroeder-pitch:alpha0_deg=11,amp_deg=7,n_freq=6,period_s=1.2,duration_s=2.4"}
  - {name: stall_gen_mix, spec: "harmonic-pitch:alpha0_deg=10,amp_deg=6,freq_hz=2,duration_s=2+harmonic-plunge:amp_m=0.2,freq_hz=3,duration_s=2"}
  - {name: stall_gen_ramp_20, spec: "ramp-pitch:alpha0_deg=0,rate_deg_per_s=25,duration_s=1.3,hold_s=0.5"}
  - {name: stall_gen_pitch_10hz, spec: "harmonic-pitch:alpha0_deg=10,amp_deg=4,freq_hz=10,duration_s=1"}
