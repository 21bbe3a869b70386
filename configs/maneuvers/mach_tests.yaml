# Test motions of the Mach-sweep ROM, flown at M = 0.35, 0.45 and 0.55 (never trained on): the paper's
# four (attached flow) and three into light stall (up to 13 deg, past the stall angle at M >= 0.45).
maneuvers:
  - name: plunge_1hz
    spec: harmonic-plunge:alpha0_deg=0,amp_m=0.5,freq_hz=1,duration_s=3
  - name: ramp_10dps
    spec: ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=1
  - name: pitch_0p5hz
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=0.5,duration_s=3
  - name: pitch_2p5hz
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=2.5,duration_s=3
  - name: light_pitch_1hz
    spec: harmonic-pitch:alpha0_deg=8,amp_deg=5,freq_hz=1,duration_s=3
  - name: light_pitch_3hz
    spec: harmonic-pitch:alpha0_deg=8,amp_deg=5,freq_hz=3,duration_s=2
  - name: light_plunge_2hz
    spec: harmonic-plunge:alpha0_deg=8,amp_m=0.3,freq_hz=2,duration_s=2
