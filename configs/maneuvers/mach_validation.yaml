# Held-out validation maneuvers of the Mach-sweep ROM: the quickstart's four (attached flow) and one
# into light stall; none a chirp or a test motion.
maneuvers:
  - name: val_schroeder
    spec: schroeder-pitch:alpha0_deg=1,amp_deg=4,n_freq=6,period_s=1,duration_s=2
  - name: val_plunge_3hz
    spec: harmonic-plunge:alpha0_deg=2,amp_m=0.25,freq_hz=3,duration_s=2
  - name: val_pitch_1p5hz
    spec: harmonic-pitch:alpha0_deg=-2,amp_deg=4,freq_hz=1.5,duration_s=2
  - name: val_pitch_4hz
    spec: harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=4,duration_s=1
  - name: val_light_stall
    spec: harmonic-pitch:alpha0_deg=8,amp_deg=4,freq_hz=2,duration_s=2
