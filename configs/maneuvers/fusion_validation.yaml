# One short expensive-level maneuver held out for validation of the fused ROM (its cost counts).
maneuvers:
  - name: rans_val_pitch
    spec: harmonic-pitch:alpha0_deg=2,amp_deg=7,freq_hz=1.5,duration_s=1
