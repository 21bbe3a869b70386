# configs/stall.yaml with the hidden states of a physics model among the inputs (model.states):
# the Leishman-Beddoes model, its constants fitted on the training loads from the printed NACA 0012
# table (model.states_fit below; the printed table is not the data's truth: T_vl 7 against 5.95,
# T_f 3 against 2.1 semichords), is simulated on each motion, and its separation point f'', vortex
# clock tau_v and vortex lift CN_v, with f' and CN' (model.states below), join the inputs the
# Gaussians see. Measured in reports/stall.md (probes physics-inputs and stall-physics,
# scripts/stall_probes.py). A ROM with states runs step by step (rom.stepper), on whole motions and
# in the exports (rbfnet.chain).
name: stall_physics
data:
  dt_s: 4.0e-3            # 0.82 semichords a step
  train:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_training_wide.yaml   # fourteen: eight left the held-out motions under-covered
  validation:
    - model: beddoes-leishman
      # six maneuvers across the stall envelope: with the three of stall_validation.yaml (two of them
      # peak below 14 deg) and the printed table's states the kept ROM's Cm was a lottery of the seed
      # (reports/stall_seeds.md at cfe61ab); with the fitted constants one stage holds the same
      # held-out Cm with either set (variant one stage, the narrow validation set)
      maneuvers: maneuvers/stall_validation_wide.yaml
  test:
    - model: beddoes-leishman
      maneuvers: maneuvers/stall_tests.yaml
model:
  # alpha_e lagged by 0.5 to 16 semichords (the B-L lags span 1.7-11): the separation and vortex
  # state follow the motion's recent past, which these carry without the ROM's own errors; six
  # lags scored better on validation than three (1, 3, 10: variant chosen-memory3 of the report)
  memory: [0.5, 1, 2, 4, 8, 16]
  # f'', tau_v and CN_v of the B-L model: the separation and vortex state that the lags above carry
  # only linearly (stall onset switches them on); and f' and CN', the chain's separation point
  # before its boundary-layer lag and its lagged normal force: from the same 8 seeds the five scored
  # lower on validation than f'', tau_v, CN_v alone on 7 of 8 seeds (mean 0.006979 against 0.007162)
  # and than f' without CN' on 6 of 8 (mean 0.007022), and held the held-out Cm at 0.68-0.77 %
  # against 0.69-0.79 % and 0.70-0.76 % (variants the states of beddoes-leishman and -sep of
  # reports/stall_seeds.md, each with the constants fitted)
  states: beddoes-leishman-sep-cn
  # the constants of that B-L model fitted on the training loads (rbfnet.aero.calibration): its time
  # constants, separation-curve widths and centre of pressure, the nine the built-in level
  # calibrated on McAlister's frames. From the same 8 seeds the config scored lower on validation
  # than the published constants on 8 of 8 seeds (mean 0.006979 against 0.008434) and held the
  # held-out mean CN at 0.40-0.45 % against 0.62-0.71 %, Cm at 0.68-0.77 % against 1.01-1.13 %
  # (variant the published constants of reports/stall_seeds.md)
  states_fit: [tf, tvl, tv, tp, s1, s2, k1, k2, x_v]
  # the Gaussians see u[k+1] and its memory, not the fed-back loads (the ROM's own predictions in a
  # free run; they still enter through the linear term): variant chosen-rbf1 of the report
  rbf_lags: 0
  # a stage (two, below): on validation 2 x 48, 96, 200, 400, 600 centres score 0.006948, 0.006876,
  # 0.006964, 0.007056, 0.006986, one fit each (reports/stall_peers_states.md); from the same 8 seeds
  # 96 scored a mean of 0.006989 against 200's 0.006979 (variant 96 centres of reports/stall_seeds.md):
  # 96 scores lower in one fit by less than the seed moves 200, and 200 is kept
  n_centers: 200
  # one width per centre and input channel (an axis-aligned ellipsoid; the states switch on over
  # scales unlike the lags'): from the same 8 seeds it scored lower on validation than one width per
  # centre on 3 of 8 (mean 0.006979 against 0.007029) and held the held-out Cm at 0.68-0.77 % against
  # 0.70-0.76 % (variant one width per centre of reports/stall_seeds.md): with the published
  # constants it was lower on 8 of 8 (the report at cfe61ab); with the fitted ones the two are
  # within the seed spread
  width: dim
training:
  width_scale: 1.5        # narrower than the default: the vortex loads are sharp
  start_weight: 1.0       # starts weighted as other samples (the default 30: variant +centres of the report)
  phases:
    - kind: teacher       # the default: 60 epochs, centres and widths by Adam, the head by ridge
    # the free-running fine-tuning: with rbf_lags 0 the head that minimises the free-run error of
    # whole training maneuvers is one ridge solve (rbfnet.response), where the default L-BFGS
    # phase takes gradient steps on windows; it scored better on validation, and an L-BFGS phase
    # after it changed nothing (variants +start and chosen+free of the report)
    - kind: output-error
fusion:
  # two stages: a second ROM of this config takes the first one's free-run prediction y~ among its
  # inputs (Eq. 7 with a secondary of the same level, configs/stall_cascade.yaml's cascade), trained
  # first into the run's secondary/; lower on validation than one stage on 7 of 8 seeds
  # (reports/stall_seeds.md) at 400 Gaussians a step, two thirds of configs/stall.yaml's
  stages: 2
