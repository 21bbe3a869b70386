# Shortcuts for the studies that write reports/ (each prints its figures). Run from a shell with
# the project installed (pip install -e ".[dev]"); PYTHON picks another interpreter.
PYTHON ?= python

.PHONY: test quickstart paper fusion mcalister mach hierarchy bench peers campaign stall probes lpv states

test:          ## the test suite (the README's command; about 7 minutes on 2 cores)
	$(PYTHON) -m pytest -q

quickstart:    ## reports/quickstart.md: python train.py as a new user runs it, the figures of the README's results
	$(PYTHON) scripts/quickstart_report.py

paper:         ## reports/paper.md: the paper's studies side by side with ours (about 5 minutes on idle cores)
	$(PYTHON) scripts/reproduce_paper.py

fusion:        ## reports/fusion_curves.md: cost-accuracy curves of each fusion strategy, three studies (about half an hour)
	$(PYTHON) scripts/fusion_curves.py

mcalister:     ## reports/mcalister.md: the fused ROM on the McAlister measurements (about 12 minutes)
	$(PYTHON) scripts/mcalister_study.py --sweep

mach:          ## reports/mach.md: one ROM across Mach numbers beside single-Mach ROMs, and on the measurements (about 35 minutes)
	$(PYTHON) scripts/mach_study.py

stall:         ## reports/stall.md: where the stall ROM misses, why, and every variant tried, the cascade among them (about 30 minutes)
	$(PYTHON) scripts/stall_study.py

probes:        ## reports/stall.md section 6: changes to the stall ROM measured before they enter the package (about 12 minutes)
	$(PYTHON) scripts/stall_probes.py

states:        ## reports/stall_peers_states.md, mcalister_states.md, stall_seeds.md: every model given the B-L model's states, model.states, and what the seed moves, the validation set, the stages and the state models do (about 57 minutes)
	$(PYTHON) benchmarks/stall_peers.py --states
	$(PYTHON) scripts/mcalister_study.py --states
	$(PYTHON) scripts/stall_seeds.py

lpv:           ## reports/lpv_probe.md: the loop on the past loads scheduled by M (Mach sweep) and by the angle (stall), issues 15 and 17 (about 11 minutes)
	$(PYTHON) scripts/lpv_probe.py --all --out reports/lpv_probe.md

campaign:      ## reports/openfoam.md section 6: a CFD campaign on 1 and 2 Dask workers, MPI ranks, the paper-size campaign projected (about 7 minutes; OpenFOAM)
	$(PYTHON) scripts/campaign_study.py

hierarchy:     ## reports/hierarchy/: the built-in levels against the measurements (the table kept in validate_hierarchy.txt)
	$(PYTHON) scripts/validate_hierarchy.py | tee reports/hierarchy/validate_hierarchy.txt

bench:         ## speeds, printed and kept in reports/bench_*.txt (the README's timings are checked against them)
	$(PYTHON) benchmarks/bench_rollout.py | tee reports/bench_rollout.txt
	$(PYTHON) benchmarks/bench_rollout.py --config configs/stall.yaml --batches 1 64 | tee reports/bench_rollout_stall.txt
	$(PYTHON) benchmarks/bench_rollout.py --config configs/stall_cascade.yaml --batches 1 64 | tee reports/bench_rollout_cascade.txt
	$(PYTHON) benchmarks/bench_rollout.py --config configs/stall_physics.yaml --batches 1 64 | tee reports/bench_rollout_stall_physics.txt
	$(PYTHON) benchmarks/bench_simulate.py | tee reports/bench_simulate.txt
	$(PYTHON) benchmarks/bench_training.py | tee reports/bench_training.txt
	$(PYTHON) benchmarks/bench_fmu.py | tee reports/bench_fmu.txt
	$(PYTHON) benchmarks/bench_fmu.py --config configs/stall.yaml | tee reports/bench_fmu_stall.txt
	$(PYTHON) benchmarks/bench_fmu.py --config configs/stall_physics.yaml | tee reports/bench_fmu_stall_physics.txt

peers:         ## reports/peers.md: rbfnet beside RBFInterpolator, SysIdentPy, two LSTMs, deepSI (about 16 minutes; the bench extra)
	$(PYTHON) benchmarks/peers.py
