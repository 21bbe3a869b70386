# The paper's Fig. 13 test at M = 0.6: alpha = 5 deg sin(omega t), f = 0.5 Hz.
maneuvers:
  - name: pitch_0p5hz_5deg
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=0.5,duration_s=3
