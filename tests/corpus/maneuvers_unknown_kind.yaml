# a maneuver list with a misspelled kind (harmonic-pich)
- name: ok
  spec: harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2
- name: typo
  spec: harmonic-pich:amp_deg=2,freq_hz=2,duration_s=0.2
