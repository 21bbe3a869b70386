# Training maneuvers reaching light and deep dynamic stall on the viscous level (up to 19-20 deg):
# the paper's chirp design moved up the angle range, with sweeps in both directions, a Schroeder
# sweep and a ramp, so that every part of the stall envelope is seen at several rates. Beyond the
# paper. Four maneuvers were too few: free-running fine-tuning then fitted them and lost on
# held-out motions (scripts/free_vs_teacher.py).
maneuvers:
  - {name: stall_chirp_pitch_5, spec: "chirp-pitch:alpha0_deg=5,amp_deg=10,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_8, spec: "chirp-pitch:alpha0_deg=8,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_10, spec: "chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_pitch_13, spec: "chirp-pitch:alpha0_deg=13,amp_deg=6,f0_hz=6,f1_hz=1,duration_s=3"}
  - {name: stall_chirp_plunge_10, spec: "chirp-plunge:alpha0_deg=10,amp_m=0.4,f0_hz=1,f1_hz=6,duration_s=3"}
  - {name: stall_chirp_plunge_14, spec: "chirp-plunge:alpha0_deg=14,amp_m=0.3,f0_hz=6,f1_hz=1,duration_s=3"}
  - {name: stall_schroeder_10, spec: "schroeder-pitch:alpha0_deg=10,amp_deg=8,n_freq=8,period_s=1.5,duration_s=3"}
  - {name: stall_ramp, spec: "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2"}
