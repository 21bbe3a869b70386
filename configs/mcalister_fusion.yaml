# Real measurements as the expensive level (issue 5): the McAlister et al. (1982) NACA 0012
# dynamic-stall frames at M = 0.3, as a cascade of ROMs of the frames (issue 15, as
# configs/stall_cascade.yaml): a first ROM of the calibration frames (this file with
# fusion.stages: 1, the study's unfused ROM), then each later one with the previous one's free-run
# prediction y~ among its inputs (Eq. 7). Their Gaussians see a state of the stalled flow, y~,
# beside the motion. On the held-out calibration frames it scores better than a secondary of the
# `indicial` or the `beddoes-leishman` level ("Which secondary, and how many stages" in
# reports/mcalister.md). Eight calibration frames (both regimes, k 0.05-0.2) are held out of
# training to select the model; the 21 validation frames are never seen
# (scripts/mcalister_study.py predicts them from their motion alone).
name: mcalister_fusion
condition: {mach: 0.3, chord_m: 0.61}
data:
  # 4 ms = 1.3 semichord times (23 steps a cycle at k = 0.2, 4700 at k = 0.001): n = 4 lags span
  # 5 semichords, the separation and vortex time scale; against 4 ms, the held-out calibration
  # frames' median CL came out worse at 2 ms and at 1 ms (scripts/mcalister_study.py --sweep,
  # "Settings compared" in reports/mcalister.md)
  dt_s: 4.0e-3
  outputs: [CL, Cm]       # what the balance-free pressure integration measured (CN needs the noisy CD)
  train:
    - mcalister: calibration
      cycles: 3
      frames: [7019, 7023, 7101, 7108, 7110, 7112, 7117, 7118, 7120, 7202, 7205, 7212, 7214,
               7222, 7300, 7305, 9208, 9213, 9218, 9221, 9223, 10022, 10104, 10108, 10113,
               10118, 10123, 10202, 10207, 10211, 10212, 10221, 10222, 10309, 12102, 14208, 14218]
  validation:             # held-out calibration frames: select ridge and epochs
    - mcalister: calibration
      cycles: 3
      frames: [7113, 7121, 9214, 9302, 10117, 10204, 10305, 14220]
model:
  n_centers: 256          # 96 -> 256: held-out calibration mean CL better ("96 centres" of the sweep)
  # input memory (the angle lagged by 0.5 to 16 semichords) seen by the Gaussians in place of the
  # fed-back loads, as configs/stall.yaml (issue 15): "no memory" of the sweep
  memory: [0.5, 1, 2, 4, 8, 16]
  rbf_lags: 0
training:
  phases:                 # the ridge initialisation is hard to beat on these data: the teacher phase
    - {kind: teacher, epochs: 20}   # moves it by 1 %, the free phase never improved it
    - {kind: free, epochs: 8}
fusion:
  # five stages: on the held-out calibration frames the validation score falls from one stage to
  # five and rises at six ("Which secondary, and how many stages" in reports/mcalister.md); every
  # stage has the settings above and is trained in turn, first to last, into secondary/.../
  stages: 5
  strategy: inputs
