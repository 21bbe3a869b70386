# The six training maneuvers of Ghoreyshi et al. (2013), Fig. 4: three pitch and three plunge
# linear-frequency chirps, 1 -> 6 Hz over 3 s (k = 0.031 -> 0.185 at M = 0.3, c = 1 m),
# starting from steady flow at alpha = -5, 0 and 5 deg. Pitch amplitude 5 deg, plunge 0.5 m.
maneuvers:
  - name: chirp_pitch_m5
    spec: chirp-pitch:alpha0_deg=-5,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_pitch_0
    spec: chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_pitch_p5
    spec: chirp-pitch:alpha0_deg=5,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_plunge_m5
    spec: chirp-plunge:alpha0_deg=-5,amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_plunge_0
    spec: chirp-plunge:alpha0_deg=0,amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_plunge_p5
    spec: chirp-plunge:alpha0_deg=5,amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3
