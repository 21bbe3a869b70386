# Held-out validation maneuvers for the quickstart: inside the training range of angle and
# frequency, but none of them a chirp or one of the paper's test motions; their starts from steady
# flow range from slow to fast (up to 75 deg/s), as the motions a ROM must start from do.
maneuvers:
  - name: val_schroeder
    spec: schroeder-pitch:alpha0_deg=1,amp_deg=4,n_freq=6,period_s=1,duration_s=2
  - name: val_plunge_3hz
    spec: harmonic-plunge:alpha0_deg=2,amp_m=0.25,freq_hz=3,duration_s=2
  - name: val_pitch_1p5hz
    spec: harmonic-pitch:alpha0_deg=-2,amp_deg=4,freq_hz=1.5,duration_s=2
  - name: val_pitch_4hz
    spec: harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=4,duration_s=1
