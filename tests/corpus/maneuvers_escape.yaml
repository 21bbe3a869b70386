# a maneuver whose name would write outside the output folder
- name: ../../escaped
  spec: harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.2
