# Motions the quickstart ROM never trained on, inside its training range of angle (-10 ... 10 deg
# pitch, plunge-induced angles up to 10 deg) and frequency (1 ... 6 Hz): Schroeder sweeps, spirals,
# doublets, steps, other harmonics and pitch + plunge.
maneuvers:
  - name: gen_schroeder
    spec: schroeder-pitch:alpha0_deg=2,amp_deg=4,n_freq=6,period_s=1,duration_s=2
  - name: gen_spiral
    spec: spiral-pitch:alpha0_deg=0,rate_deg_per_s=3,freq_hz=2,duration_s=2.5
  - name: gen_doublet
    spec: doublet-pitch:alpha0_deg=3,amp_deg=4,duration_s=2
  - name: gen_step
    spec: step-pitch:alpha0_deg=0,amp_deg=5,duration_s=1,rise_s=0.1
  - name: gen_ramp_down
    spec: ramp-pitch:alpha0_deg=8,rate_deg_per_s=-8,duration_s=2
  - name: gen_pitch_4hz
    spec: harmonic-pitch:alpha0_deg=-3,amp_deg=4,freq_hz=4,duration_s=1.5
  - name: gen_plunge_2hz
    spec: harmonic-plunge:alpha0_deg=3,amp_m=0.3,freq_hz=2,duration_s=2
  - name: gen_pitch_plunge
    spec: harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=2,duration_s=2+harmonic-plunge:amp_m=0.2,freq_hz=3,duration_s=2
