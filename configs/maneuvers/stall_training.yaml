# Training maneuvers reaching light and deep dynamic stall on the viscous level (18-20 deg): the
# paper's chirp design moved up the angle range. Beyond the paper.
maneuvers:
  - name: stall_chirp_pitch_5
    spec: chirp-pitch:alpha0_deg=5,amp_deg=10,f0_hz=1,f1_hz=6,duration_s=3
  - name: stall_chirp_pitch_10
    spec: chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=3
  - name: stall_chirp_plunge_10
    spec: chirp-plunge:alpha0_deg=10,amp_m=0.4,f0_hz=1,f1_hz=6,duration_s=3
  - name: stall_ramp
    spec: ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2
