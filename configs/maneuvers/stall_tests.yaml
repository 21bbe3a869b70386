maneuvers:
  - name: stall_pitch_1hz
    spec: harmonic-pitch:alpha0_deg=10,amp_deg=8,freq_hz=1,duration_s=3
  - name: stall_pitch_3hz
    spec: harmonic-pitch:alpha0_deg=10,amp_deg=8,freq_hz=3,duration_s=2
  - name: stall_plunge_2hz
    spec: harmonic-plunge:alpha0_deg=12,amp_m=0.3,freq_hz=2,duration_s=2
