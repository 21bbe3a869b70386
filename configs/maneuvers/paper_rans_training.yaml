# The paper's two short RANS training maneuvers (Ghoreyshi et al. 2013, §4.3, Fig. 11): a 1-s
# pitch chirp and a 10 deg/s ramp from -10 deg for 2 s. Both sweep the angle from low to high.
maneuvers:
  - name: rans_chirp_pitch_1s
    spec: chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=1
  - name: rans_ramp_m10
    spec: ramp-pitch:alpha0_deg=-10,rate_deg_per_s=10,duration_s=2
