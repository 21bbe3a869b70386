# The two short expensive maneuvers of the fusion study on real CFD (as the paper's Fig. 11):
# 0.2 s = 20 c/V each, k = 0.05 -> 0.2, a third of a chirp; RANS only.
maneuvers:
  - name: short_pitch
    spec: chirp-pitch:alpha0_deg=0,amp_deg=5,k0=0.05,k1=0.2,duration_s=0.2
  - name: short_plunge
    spec: chirp-plunge:alpha0_deg=0,amp_m=0.25,k0=0.05,k1=0.2,duration_s=0.2
