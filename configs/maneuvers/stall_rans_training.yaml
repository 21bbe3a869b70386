# The two short expensive-level maneuvers of the stall-range fusion study, in the paper's design
# (§4.3: a 1-s chirp and a 2-s ramp) moved up the angle range: a pitch chirp around 10 deg that
# reaches 19 deg, and a ramp through static stall to 20 deg.
maneuvers:
  - {name: stall_rans_chirp_1s, spec: "chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=1"}
  - {name: stall_rans_ramp, spec: "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2"}
