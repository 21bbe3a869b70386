# The eight stall-range training maneuvers of stall_training.yaml and six more (issue 15): slower and
# faster chirps (0.5-8 Hz) from other mean angles in both directions, a plunge chirp at 12 deg, a
# Schroeder sweep at 13 deg, a pitch + plunge chirp and a fast ramp to 20 deg. The data cost 1.7x the
# simulated seconds of the eight (39 s against 23 s). What they change: reports/stall.md (section 4).
maneuvers:
  - {name: stall_chirp_pitch_5, spec: "chirp-pitch:alpha0_deg=5,amp_deg=10,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_8, spec: "chirp-pitch:alpha0_deg=8,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_10, spec: "chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_13, spec: "chirp-pitch:alpha0_deg=13,amp_deg=6,f0_hz=6,f1_hz=1,duration_s=3"}
  - {name: stall_chirp_plunge_10, spec: "chirp-plunge:alpha0_deg=10,amp_m=0.4,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_plunge_14, spec: "chirp-plunge:alpha0_deg=14,amp_m=0.3,f0_hz=6,f1_hz=1,duration_s=3"}
  - {name: stall_schroeder_10, spec: "schroeder-pitch:alpha0_deg=10,amp_deg=8,n_freq=8,period_s=1.5,duration_s=3"}
  - {name: stall_ramp, spec: "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2"}
  - {name: stall_chirp_pitch_11, spec: "chirp-pitch:alpha0_deg=11,amp_deg=7,f0_hz=0.5,f1_hz=8,duration_s=3"}
  - {name: stall_chirp_pitch_7, spec: "chirp-pitch:alpha0_deg=7,amp_deg=11,f0_hz=8,f1_hz=0.5,duration_s=3"}
  - {name: stall_chirp_plunge_12, spec: "chirp-plunge:alpha0_deg=12,amp_m=0.35,f0_hz=0.5,f1_hz=7,duration_s=3"}
  - {name: stall_schroeder_13, spec: "schroeder-pitch:alpha0_deg=13,amp_deg=6,n_freq=10,period_s=1.5,duration_s=3"}
  - {name: stall_mix_chirp, spec: "chirp-pitch:alpha0_deg=10,amp_deg=6,f0_hz=1,f1_hz=5,duration_s=3+chirp-plunge:amp_m=0.25,f0_hz=5,f1_hz=1,duration_s=3"}
  - {name: stall_ramp_fast, spec: "ramp-pitch:alpha0_deg=2,rate_deg_per_s=40,duration_s=1,hold_s=0.55"}
