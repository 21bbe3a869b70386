# The real-CFD training chirps (issue 8): 0.6 s = 61 c/V at M = 0.3 (c = 1 m), k = 0.03 -> 0.2,
# from steady flow at alpha = 0. Pitch about c/4 with 5 deg amplitude; plunge with 0.25 c, an
# effective angle 2 k h / c of 0.9 deg at the start and 5.7 deg at the end. Run at both
# fidelities by scripts/openfoam_dataset.py (22 CPU-min each with RANS).
maneuvers:
  - name: chirp_pitch
    spec: chirp-pitch:alpha0_deg=0,amp_deg=5,k0=0.03,k1=0.2,duration_s=0.6
  - name: chirp_plunge
    spec: chirp-plunge:alpha0_deg=0,amp_m=0.25,k0=0.03,k1=0.2,duration_s=0.6
