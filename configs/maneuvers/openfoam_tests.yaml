# Held-out test harmonics of the real-CFD dataset: two cycles each, inside the chirps' range of
# frequency and amplitude (pitch 4 deg at k = 0.15; plunge 0.2 c at k = 0.18, 4.1 deg effective).
maneuvers:
  - name: test_pitch_k015
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=4,k=0.15,cycles=2
  - name: test_plunge_k018
    spec: harmonic-plunge:amp_m=0.2,k=0.18,cycles=2
