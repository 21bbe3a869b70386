# Training maneuvers of the Mach-sweep ROM (configs/mach_sweep.yaml), flown at M = 0.2, 0.3, 0.4 and
# 0.5: the paper's six chirps (pitch and plunge from alpha = -5, 0, 5 deg; 1 -> 6 Hz over 3 s) and two
# from alpha = 8 deg, which reach 13 deg: light stall at the higher Mach numbers, where the
# Beddoes-Leishman stall angle falls (alpha1 15.3 deg at M <= 0.3, 12.5 at 0.4, 10.5 at 0.5).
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
  - name: chirp_pitch_p8
    spec: chirp-pitch:alpha0_deg=8,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
  - name: chirp_plunge_p8
    spec: chirp-plunge:alpha0_deg=8,amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3
