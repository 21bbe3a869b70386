# Which RANS runs to buy (issue 16): designs of the fusion study on real CFD, each at the RANS cost
# of its two short maneuvers (openfoam_rans_short.yaml: two runs of 20 c/V, each after the 10 c/V
# spin-up, 61 c/V in all). RANS only.
maneuvers:
  # one run of 51 c/V: a Schroeder sweep of 2, 4 and 6 Hz (k = 0.06, 0.12, 0.18), 5 deg in all
  - name: design_schroeder
    spec: schroeder-pitch:alpha0_deg=0,amp_deg=5,n_freq=3,period_s=0.5,duration_s=0.5
  # a pitch and a plunge harmonic of 20 c/V each at k = 0.12 (the short chirps' band is 0.05-0.2)
  - name: design_pitch_k012
    spec: harmonic-pitch:alpha0_deg=0,amp_deg=5,k=0.12,duration_s=0.2
  - name: design_plunge_k012
    spec: harmonic-plunge:amp_m=0.25,k=0.12,duration_s=0.2
