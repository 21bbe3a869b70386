maneuvers:
  - name: stall_val_pitch_2hz
    spec: harmonic-pitch:alpha0_deg=11,amp_deg=7,freq_hz=2,duration_s=1.5
  - name: stall_val_schroeder
    spec: schroeder-pitch:alpha0_deg=9,amp_deg=6,n_freq=6,period_s=1,duration_s=2
