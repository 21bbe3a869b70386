# The paper's fusion test (§4.3, Fig. 12): pitch oscillation 0.5 Hz from 0 deg, 10 deg amplitude.
maneuvers:
  - name: pitch_0p5hz_10deg
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=10,freq_hz=0.5,duration_s=3
