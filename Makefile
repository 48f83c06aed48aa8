# thinwall — every target bootstraps .venv itself (python3 -m venv + pip install -e .[test]).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TW     := $(BIN)/thinwall
OUT    := results

.PHONY: venv demo test lint smoke figures bench bench-sweep bench-stiff bench-modes bench-control bench-edges pbh clean fig-3.3 table-3.2 table-3.3 modes-converged \
        part-modal part-mesh part-frf part-boring-bar part-pass bench-pass bench-taptest \
        fig-4.1 fig-4.2 fig-4.3 fig-4.3-limit fig-4.4 fig-4.5 fig-5.5 fig-5.6 fig-5.8 fig-5.9 \
        fig-7.3 fig-7.4 fig-7.5 fig-7.6 fig-7.7 fig-7.8 \
        fig-7.10 fig-7.11 fig-7.12 fig-7.13 fig-7.14 fig-7.15 fig-7.16 fig-7.17 fig-7.18

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

## demo: the default case end to end: FEM modes and checks, stability lobes without and
## with the passive arm, figures -> results/fig_4_1/
demo: $(STAMP)
	$(TW) validate configs/paper/fig_4_1.yaml
	$(TW) run configs/paper/fig_4_1.yaml --jobs 2

## test: the test suite (about 4-5 minutes on 2 cores): one test file per core (pytest-xdist),
## BLAS on one thread in each (two BLAS pools on two cores spin against each other: 2.8x slower)
test: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $(BIN)/python -m pytest -q -n auto --dist loadfile

## lint: ruff, and the import contracts of docs/architecture.md (layers, no cycle, the numerical core free of I/O)
lint: $(STAMP)
	$(BIN)/ruff check thinwall_cli tests bench docs/scripts
	$(BIN)/lint-imports

## smoke: every shipped case validates; the CLI runs on the small cases (and identifies the tap test)
smoke: $(STAMP)
	for f in configs/*/*.yaml; do $(TW) validate $$f || exit 1; done
	$(TW) modes configs/paper/table_3_2.yaml --out $(OUT)/smoke --no-plots
	$(TW) plot $(OUT)/smoke/table_3_2.h5
	$(TW) lobes configs/examples/smoke.yaml --out $(OUT)/smoke --jobs 2 --no-resume
	$(TW) tune configs/paper/fig_7_3.yaml --out $(OUT)/smoke --no-plots
	$(TW) export $(OUT)/smoke/smoke_lobes.h5 --csv $(OUT)/smoke/csv
	$(TW) identify configs/examples/tap_test.yaml --out $(OUT)/smoke --no-plots
	$(TW) run configs/examples/modal_part.yaml --out $(OUT)/smoke --jobs 2

## figures: every figure and table reproduced so far, and the pass map of the pass example
figures: fig-3.3 table-3.2 table-3.3 modes-converged fig-4.1 fig-4.2 fig-4.3 fig-4.5 fig-5.6 fig-5.9 fig-7.3 fig-7.10 part-pass

## fig-4.4: the steady cut surface without and with integral action (the fig-4.3 run)
fig-4.4: fig-4.3

## pbh: stabilisability map of the lifted passive-arm model (ch. 4.1; also part of fig-4.2)
pbh: $(STAMP)
	$(TW) pbh configs/paper/fig_4_2.yaml

## bench: the exact method against SDM at equal accuracy (prints "speedup: <ratio>" last)
bench: $(STAMP)
	$(BIN)/python bench/lobes.py

## bench-sweep: the traced lobe curve against independent speeds for fig 4.1's absolute limit (prints "traced speedup: <ratio>" last)
bench-sweep: $(STAMP)
	$(BIN)/python bench/sweep.py

## bench-control: one controller's range on the exact closed loop against the m = 8/16 Richardson reference of equal accuracy and today's m = 4 + m = 2 check (prints "speedup: <ratio>" last)
bench-control: $(STAMP)
	$(BIN)/python bench/controllers.py

## bench-edges: exact closed-loop edges of 7 shipped controllers against the m = 8/16 Richardson limit (prints "max relative gap" last)
bench-edges: $(STAMP)
	$(BIN)/python bench/closed_loop_edges.py

## bench-stiff: the exact search on the soft tube and on the aluminium tube (prints "stiffness cost ratio: <ratio>" last)
bench-stiff: $(STAMP)
	$(BIN)/python bench/stiff.py

## bench-pass: the pass map against one thinwall lobes run per station (prints "pass speedup: <ratio>" last)
bench-pass: $(STAMP)
	$(BIN)/python bench/pass.py

## bench-taptest: a steel tube's tap test, 8 seeds, references 1, 5, 8 and 1, 4, 7: kappa_crit error and bootstrap band, FRFs and seconds (prints one summary line per test last)
bench-taptest: $(STAMP)
	$(BIN)/python bench/taptest.py

## bench-modes: the exact search on the aluminium tube with 7, 14, 28, 56 kept modes, new and original exponentials (prints "modes cost ratio 56/7: <ratio>" last)
bench-modes: $(STAMP)
	$(BIN)/python bench/modes.py --reference

fig-3.3 table-3.3: $(STAMP)
	$(TW) modes configs/paper/table_3_2.yaml --out $(OUT)/table_3_2

table-3.2: $(STAMP)
	$(TW) calibrate configs/paper/table_3_2.yaml --out $(OUT)/table_3_2
	$(TW) modes configs/paper/table_3_2.yaml --out $(OUT)/table_3_2

modes-converged: $(STAMP)
	$(TW) modes configs/paper/tube_converged.yaml --out $(OUT)/tube_converged

## part-modal, part-mesh, part-frf, part-boring-bar: a part from a modal file; from a gmsh mesh; from a tap test; a flexible tool on the stiff tube
part-modal: $(STAMP)
	$(TW) run configs/examples/modal_part.yaml --jobs $(JOBS)

part-mesh: $(STAMP)
	$(TW) run configs/examples/mesh_part.yaml --jobs $(JOBS)

part-frf: $(STAMP)
	$(TW) run configs/examples/tap_test.yaml --jobs $(JOBS)

part-boring-bar: $(STAMP)
	$(TW) run configs/examples/boring_bar.yaml --jobs $(JOBS)

## part-pass: a boring pass along the aluminium tube (the pass map, the programme, the form)
part-pass: $(STAMP)
	$(TW) pass configs/examples/pass_alu_tube.yaml --jobs $(JOBS)

JOBS ?= 2

fig-4.1 fig-4.2 fig-4.3 fig-4.5 fig-5.9: $(STAMP)
	$(TW) run configs/paper/$(subst .,_,$(subst -,_,$@)).yaml --jobs $(JOBS)

# fig 4.3 also as the controlled lobe diagram (the limit 26 min on 2 cores; docs/methods.md)
fig-4.3: fig-4.3-limit
fig-4.3-limit: $(STAMP)
	$(TW) run configs/paper/fig_4_3_limit.yaml --jobs $(JOBS)

# figs 5.5, 5.6 and 5.8 all come from the 1-DOF case
fig-5.5 fig-5.6 fig-5.8: $(STAMP)
	$(TW) lobes configs/paper/fig_5_6.yaml --jobs $(JOBS)

clean:
	rm -rf $(OUT)/*/ .pytest_cache

# figs 7.3-7.8: the two-mass benchmark; figs 7.10-7.18: the magnetic bearing (LQR and Kalman)
fig-7.3 fig-7.4 fig-7.5 fig-7.6 fig-7.7 fig-7.8: $(STAMP)
	$(TW) tune configs/paper/fig_7_3.yaml

fig-7.10 fig-7.11 fig-7.12 fig-7.13 fig-7.14 fig-7.15 fig-7.16 fig-7.17 fig-7.18: $(STAMP)
	$(TW) tune configs/paper/fig_7_10.yaml
