# The attached-flow cheap level for the McAlister frames: a ROM of the `indicial` ("Euler") model
# at the wind tunnel's condition (M = 0.3, c = 0.61 m), from chirps over the frames' envelope. The
# study's secondary until issue 15; now one of those that "Which secondary" in reports/mcalister.md
# sets beside the cascade of configs/mcalister_fusion.yaml (scripts/mcalister_study.py).
name: mcalister_secondary
condition: {mach: 0.3, chord_m: 0.61}
data:
  dt_s: 4.0e-3            # the primary's step (y~ is sampled on the primary's grid)
  train:
    - model: indicial
      maneuvers: maneuvers/mcalister_secondary.yaml
  validation:
    - model: indicial
      maneuvers:
        - {name: mc_sec_val_pitch, spec: "harmonic-pitch:alpha0_deg=10,amp_deg=10,k=0.1,cycles=3"}
        - {name: mc_sec_val_ramp, spec: "ramp-pitch:alpha0_deg=-5,rate_deg_per_s=20,duration_s=1.5"}
