# The paper's test motions (Ghoreyshi et al. 2013, §4.2, Figs. 9-10), M = 0.3, c = 1 m.
maneuvers:
  - name: plunge_1hz
    spec: harmonic-plunge:alpha0_deg=0,amp_m=0.5,freq_hz=1,duration_s=3
  - name: ramp_10dps
    spec: ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=1
  - name: pitch_0p5hz
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=0.5,duration_s=3
  - name: pitch_2p5hz
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=2.5,duration_s=3
