# Training motions of the cheap (indicial, attached-flow) level for the McAlister study: chirps
# over the frames' whole envelope (alpha -7 ... 25 deg, k 0.005 ... 0.25 at M = 0.3, c = 0.61 m:
# 0.27 ... 13 Hz), swept both ways, pitch only (the frames are pitch oscillations about c/4).
maneuvers:
  - {name: mc_chirp_up_a, spec: "chirp-pitch:alpha0_deg=9,amp_deg=16,k0=0.005,k1=0.25,duration_s=8"}
  - {name: mc_chirp_down_a, spec: "chirp-pitch:alpha0_deg=9,amp_deg=16,k0=0.25,k1=0.005,duration_s=8"}
  - {name: mc_chirp_up_b, spec: "chirp-pitch:alpha0_deg=14,amp_deg=8,k0=0.005,k1=0.25,duration_s=8"}
  - {name: mc_schroeder, spec: "schroeder-pitch:alpha0_deg=9,amp_deg=12,n_freq=12,period_s=2,duration_s=4"}
