# The endoproto pipeline: every artefact of a case is a target under out/<case>/, rebuilt only
# when an executable or script it uses, an input, or a parameter that affects it changes.
#
#   make -C pipeline                        all artefacts of the default case, samples/cases/s-tube.mk
#   make -C pipeline CASE=s-tube            all artefacts of samples/cases/s-tube.mk
#   make -C pipeline CASE=aorta -j2         the real MR angiogram case
#   make -C pipeline CASE=s-tube clean
#   make -C pipeline CASE=s-tube list       the artefacts, one per line
#
# A case file (samples/cases/<case>.mk, or CASE_FILE=path) sets the variables documented in
# samples/cases/README.md; any of them can also be given on the command line.

CASE ?= s-tube
TOP := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
CASE_FILE ?= $(TOP)/samples/cases/$(CASE).mk
BIN ?= $(TOP)/build/bin
OUT ?= $(TOP)/out/$(CASE)
SHARED_DATA ?= $(abspath $(TOP)/../shared/data)
PYTHON ?= /usr/bin/python3

ifeq ($(wildcard $(CASE_FILE)),)
$(error no case file $(CASE_FILE): choose CASE among $(basename $(notdir $(wildcard $(TOP)/samples/cases/*.mk))))
endif
include $(CASE_FILE)

# Seeds (samples/cases/README.md): a CSV of x,y,z (LPS mm) given to the seeded segmentation
# (--seeds FILE); its first and last points are the centreline's source and target.
SEEDS ?=
ifneq ($(SEEDS),)
ifeq ($(wildcard $(SEEDS)),)
$(error case $(CASE): seeds file $(SEEDS) is missing)
endif
SEED_POINTS := $(shell awk -F, '$$1 ~ /^ *[-+.0-9]/ {gsub(/[ \t\r]/, ""); printf "%s%s,%s,%s", s, $$1, $$2, $$3; s = ";"}' $(SEEDS))
CENTRELINE_ARGS ?= --source=$(firstword $(subst ;, ,$(SEED_POINTS))) --targets='$(lastword $(subst ;, ,$(SEED_POINTS)))'
SEEDS_ARG := --seeds=$(SEEDS)
endif

# Defaults of the case variables (samples/cases/README.md).
DEVOXELISE_ARGS ?=
CENTRELINE_ARGS ?=
SLICE_POINTS ?= source;arc:0.5
DESIGN ?= $(TOP)/samples/designs/default.json
CONTROLLERS ?= passive follow agents
SIM_ARGS ?= --duration 10
LEVELS ?= 1 2 3
OPT_TARGET ?= --target-branch 0
GA_ARGS ?= --population 40 --generations 30 --seed 1
# A level's own settings replace GA_ARGS (the optimiser takes each option once).
GA_ARGS_1 ?= $(GA_ARGS)
GA_ARGS_2 ?= $(GA_ARGS)
GA_ARGS_3 ?= $(GA_ARGS)
OPT_CONTROLLER ?= follow
# A duct-motion specification (samples/motions/*.json): each controller also runs in the moving duct.
DUCT_MOTION ?=
# The optimiser's launcher, e.g. `mpirun -np 2` or `srun`: it changes no result, so it is in no
# parameter stamp (a new launcher reruns nothing).
OPT_LAUNCH ?=
ENDOSCOPE_EVERY ?= 100
ENDOSCOPE_ARGS ?= --size 320x240 --fov 100
OVERVIEW ?= yes
OVERVIEW_ARGS ?= --from auto --size 720x640
SNAPSHOTS ?= yes
SNAPSHOT_TIMES ?= 2,4,6,8,10
SNAPSHOT_ARGS ?= --from auto --size 1200x480

# A failed recipe must not leave a target that a later make would take as up to date.
.DELETE_ON_ERROR:
# A program writing several files is the rule of one of them, its report; the others follow it
# through an empty recipe, and the recipe makes them no older than it ($(FOLLOW)), so that
# make -n and -q, which take a remade file as changed, agree with a real run. (Grouped targets
# would do for a real run, but GNU make 4.3 does not carry them to their dependents under -n.)
FOLLOW := touch -c
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

PHANTOM := $(BIN)/endoproto-phantom
CONVERT := $(BIN)/endoproto-convert
DEVOXELISE := $(BIN)/endoproto-devoxelise
CENTRELINE := $(BIN)/endoproto-centreline
SIMULATE := $(BIN)/endoproto-simulate
OPTIMISE := $(BIN)/endoproto-optimise
RENDER := $(BIN)/endoproto-render
SLICES := $(BIN)/endoproto-slices
PLOT_JOINTS := $(TOP)/scripts/plot-joints
PLOT_CONVERGENCE := $(TOP)/scripts/plot-convergence
MAKE_REPORT := $(TOP)/scripts/make-report
# timed FILE CMD...: runs CMD and records its wall time in FILE (timings/<stage>.s).
TIMED := $(TOP)/pipeline/timed
T := $(OUT)/timings

# Parameter stamps: params/<name> holds the parameter text and is rewritten only when it
# changes, so a target that depends on it reruns exactly when its parameters change. Under
# make -n or -q nothing is written: a changed parameter then stands for params/<name>.changed,
# which never exists, so the dry run shows what would rerun and leaves the stamps as they were.
$(shell mkdir -p $(OUT)/params)
DRY_RUN := $(if $(findstring n,$(firstword -$(MAKEFLAGS)))$(findstring q,$(firstword -$(MAKEFLAGS))),yes)
define stamp
$(shell f='$(OUT)/params/$(1)'; v='$(subst ','\'',$(strip $(2)))'; if [ -f "$$f" ] && [ "$$(cat "$$f")" = "$$v" ]; then printf '%s' "$$f"; elif [ -n '$(DRY_RUN)' ]; then printf '%s' "$$f.changed"; else printf '%s\n' "$$v" > "$$f"; printf '%s' "$$f"; fi)
endef
$(OUT)/params/%.changed: ;

VOLUME := $(OUT)/volume.mha
MASK := $(OUT)/mask.nrrd
MESH := $(OUT)/mesh.vtp
GRID := $(OUT)/grid.nrrd
CL := $(OUT)/centreline.vtp
PICS := $(OUT)/pictures
# The scan, converted (every case kind but a surface model without a scan has one).
HAVE_VOLUME := yes
DEVOXELISE_INPUT := $(VOLUME)
ALL :=

# The first rule is the default goal; its prerequisites are filled in at the end of the file.
.PHONY: default all clean list navigate
default: all

# ---- Volume ----------------------------------------------------------------------------------
ifeq ($(CASE_KIND),phantom)
ALL += $(OUT)/truth.vtp $(OUT)/truth.csv $(OUT)/truth.mrk.json
$(OUT)/truth.vtp $(OUT)/truth.csv: $(VOLUME) ;
$(VOLUME): $(PHANTOM) $(call stamp,phantom,$(PHANTOM_ARGS))
	$(TIMED) $(T)/phantom.s $(PHANTOM) $(PHANTOM_ARGS) --out $(VOLUME) --truth $(OUT)/truth
	$(FOLLOW) $(OUT)/truth.vtp $(OUT)/truth.csv

$(OUT)/truth.mrk.json: $(OUT)/truth.vtp $(CONVERT)
	$(CONVERT) --quiet $< $@
else ifeq ($(CASE_KIND),scan)
INPUT_PATH := $(INPUT)
ifeq ($(wildcard $(INPUT_PATH)),)
$(error case $(CASE): input $(INPUT_PATH) is missing; put the scan there or set INPUT=path)
endif
$(VOLUME): $(INPUT_PATH) $(CONVERT)
	$(TIMED) $(T)/convert.s $(CONVERT) --quiet $(INPUT_PATH) $@
else ifeq ($(CASE_KIND),model)
# A surface model of the lumen is devoxelised in place of a scan; INPUT, optional, is the scan
# that the report's slices cut.
ifeq ($(wildcard $(MODEL)),)
$(error case $(CASE): model $(MODEL) is missing; put the surface model there or set MODEL=path)
endif
DEVOXELISE_INPUT := $(MODEL)
ifeq ($(strip $(INPUT)),)
HAVE_VOLUME :=
else
ifeq ($(wildcard $(INPUT)),)
$(error case $(CASE): input $(INPUT) is missing; put the scan there, set INPUT=path, or INPUT= for none)
endif
$(VOLUME): $(INPUT) $(CONVERT)
	$(TIMED) $(T)/convert.s $(CONVERT) --quiet $(INPUT) $@
endif
else
$(error case $(CASE): CASE_KIND must be phantom, scan or model)
endif
ifeq ($(HAVE_VOLUME),yes)
ALL += $(VOLUME) $(OUT)/volume.nrrd $(OUT)/volume.nii.gz
endif

$(OUT)/volume.nrrd $(OUT)/volume.nii.gz: $(OUT)/volume.%: $(VOLUME) $(CONVERT)
	$(CONVERT) --quiet $< $@

# ---- Devoxelise: mask, mesh, distance grid ---------------------------------------------------
ALL += $(MASK) $(MESH) $(GRID) $(OUT)/devoxelise-report.json
$(MASK) $(MESH) $(GRID): $(OUT)/devoxelise-report.json ;
$(OUT)/devoxelise-report.json: $(DEVOXELISE_INPUT) $(DEVOXELISE) $(SEEDS) \
    $(call stamp,devoxelise,$(SEEDS_ARG) $(DEVOXELISE_ARGS))
	$(TIMED) $(T)/devoxelise.s $(DEVOXELISE) $(DEVOXELISE_INPUT) $(SEEDS_ARG) $(DEVOXELISE_ARGS) --quiet --mask $(MASK) \
	  --mesh $(MESH) --grid $(GRID) --report $(OUT)/devoxelise-report.json
	$(FOLLOW) $(MASK) $(MESH) $(GRID)

# ---- Centreline -----------------------------------------------------------------------------
ALL += $(CL) $(OUT)/centreline-report.json
$(CL): $(OUT)/centreline-report.json ;
$(OUT)/centreline-report.json: $(GRID) $(MESH) $(CENTRELINE) $(call stamp,centreline,$(CENTRELINE_ARGS))
	$(TIMED) $(T)/centreline.s $(CENTRELINE) $(GRID) --mesh $(MESH) $(CENTRELINE_ARGS) --out $(CL) \
	  --report $(OUT)/centreline-report.json > /dev/null
	$(FOLLOW) $(CL)

# ---- Simulations of the default design, one per controller -----------------------------------
SIM_STAMP := $(call stamp,simulate,$(SIM_ARGS))
SIMS := $(foreach c,$(CONTROLLERS),$(OUT)/sim/$(c).csv $(OUT)/sim/$(c).json)
ALL += $(SIMS)
$(OUT)/sim/%.csv: $(OUT)/sim/%.json ;
$(OUT)/sim/%.json: $(GRID) $(CL) $(DESIGN) $(SIMULATE) $(SIM_STAMP)
	@mkdir -p $(@D)
	$(TIMED) $(T)/simulate-$*.s $(SIMULATE) --quiet --grid $(GRID) --centreline $(CL) --design $(DESIGN) \
	  --controller $* $(SIM_ARGS) --out $(OUT)/sim/$*.csv --report $(OUT)/sim/$*.json
	$(FOLLOW) $(OUT)/sim/$*.csv

# The same runs in the moving duct (DUCT_MOTION), into sim/<controller>-moving.{csv,json}: a static
# pattern rule, which takes precedence over the pattern rule above (whose stem would be
# <controller>-moving) also under make -n, where the changed stamp is a file yet to be made.
ifneq ($(strip $(DUCT_MOTION)),)
ifeq ($(wildcard $(DUCT_MOTION)),)
$(error case $(CASE): duct-motion specification $(DUCT_MOTION) is missing)
endif
MOVING_SIMS := $(foreach c,$(CONTROLLERS),$(OUT)/sim/$(c)-moving.json)
ALL += $(MOVING_SIMS) $(MOVING_SIMS:.json=.csv)
$(MOVING_SIMS): $(OUT)/sim/%-moving.json: $(GRID) $(CL) $(DESIGN) $(SIMULATE) $(DUCT_MOTION) $(SIM_STAMP) \
    $(call stamp,duct-motion,$(DUCT_MOTION))
	@mkdir -p $(@D)
	$(TIMED) $(T)/simulate-$*-moving.s $(SIMULATE) --quiet --grid $(GRID) --centreline $(CL) --design $(DESIGN) \
	  --controller $* $(SIM_ARGS) --duct-motion $(DUCT_MOTION) --out $(OUT)/sim/$*-moving.csv \
	  --report $(OUT)/sim/$*-moving.json
	$(FOLLOW) $(OUT)/sim/$*-moving.csv
endif

# ---- Optimisation levels ----------------------------------------------------------------------
# Level 1 is geometric (the centreline only); a later level starts from the population of the one
# before it and scores designs through the simulator: level 2 without contact, level 3 in the
# distance grid.
ifneq ($(strip $(LEVELS)),)
LAST_LEVEL := $(lastword $(LEVELS))
define level_rule
OPT_OUTPUTS_$(1) := $(OUT)/opt/level$(1).json $(OUT)/opt/level$(1)-history.csv \
  $(OUT)/opt/level$(1)-population.json $(OUT)/opt/level$(1)-report.json
OPT_INPUTS_$(1) := $(if $(2),--init $(OUT)/opt/level$(2)-population.json) $(if $(filter 3,$(1)),--grid $(GRID))
ALL += $$(OPT_OUTPUTS_$(1))
$(OUT)/opt/level$(1).json $(OUT)/opt/level$(1)-history.csv $(OUT)/opt/level$(1)-population.json: \
    $(OUT)/opt/level$(1)-report.json ;
$(OUT)/opt/level$(1)-report.json: $(CL) $(if $(2),$(OUT)/opt/level$(2)-population.json) \
    $(if $(filter 3,$(1)),$(GRID)) $(OPTIMISE) \
    $(call stamp,optimise-$(1),$(OPT_TARGET) $(GA_ARGS_$(1)))
	@mkdir -p $(OUT)/opt
	$(TIMED) $(T)/optimise-$(1).s $(OPT_LAUNCH) $(OPTIMISE) --level $(1) --centreline $(CL) $$(OPT_INPUTS_$(1)) $(OPT_TARGET) \
	  $(GA_ARGS_$(1)) --out $(OUT)/opt/level$(1).json --history $(OUT)/opt/level$(1)-history.csv \
	  --population-out $(OUT)/opt/level$(1)-population.json --report $(OUT)/opt/level$(1)-report.json > /dev/null
	$(FOLLOW) $(OUT)/opt/level$(1).json $(OUT)/opt/level$(1)-history.csv $(OUT)/opt/level$(1)-population.json

ALL += $(PICS)/convergence-$(1).png
$(PICS)/convergence-$(1).png: $(OUT)/opt/level$(1)-history.csv $(PLOT_CONVERGENCE)
	@mkdir -p $$(@D)
	$(PYTHON) $(PLOT_CONVERGENCE) $$< --out $$@ --title "level $(1) genetic optimisation, case $(CASE)" > /dev/null
endef
PREV_LEVEL :=
$(foreach l,$(LEVELS),$(eval $(call level_rule,$(l),$(PREV_LEVEL)))$(eval PREV_LEVEL := $(l)))

# The optimised design, simulated with OPT_CONTROLLER.
OPT_DESIGN := $(OUT)/opt/level$(LAST_LEVEL).json
ALL += $(OUT)/sim/optimised.csv $(OUT)/sim/optimised.json $(PICS)/joints-optimised.png
$(OUT)/sim/optimised.csv: $(OUT)/sim/optimised.json ;
$(OUT)/sim/optimised.json: $(GRID) $(CL) $(OPT_DESIGN) $(SIMULATE) $(SIM_STAMP) \
    $(call stamp,optimised-controller,$(OPT_CONTROLLER))
	@mkdir -p $(@D)
	$(TIMED) $(T)/simulate-optimised.s $(SIMULATE) --quiet --grid $(GRID) --centreline $(CL) \
	  --design $(OPT_DESIGN) --controller $(OPT_CONTROLLER) $(SIM_ARGS) --out $(OUT)/sim/optimised.csv \
	  --report $(OUT)/sim/optimised.json
	$(FOLLOW) $(OUT)/sim/optimised.csv
endif

# ---- Pictures ---------------------------------------------------------------------------------
ifeq ($(HAVE_VOLUME),yes)
ALL += $(PICS)/slices/slices.json
$(PICS)/slices/slices.json: $(VOLUME) $(MASK) $(CL) $(SLICES) $(call stamp,slices,$(SLICE_POINTS))
	$(TIMED) $(T)/slices.s $(SLICES) --quiet $(VOLUME) --mask $(MASK) --centreline $(CL) \
	  --points '$(SLICE_POINTS)' --out $(@D)
endif

# Joint-angle responses (scripts/plot-joints).
ALL += $(foreach c,$(CONTROLLERS),$(PICS)/joints-$(c).png)
$(PICS)/joints-%.png: $(OUT)/sim/%.csv $(PLOT_JOINTS)
	@mkdir -p $(@D)
	$(PYTHON) $(PLOT_JOINTS) $< $@

# What the endoscope's head camera sees along each simulation: PNG frames in a folder, listed
# in <folder>.txt once all are written.
ENDOSCOPE_STAMP := $(call stamp,endoscope,$(ENDOSCOPE_EVERY) $(ENDOSCOPE_ARGS))
ALL += $(foreach c,$(CONTROLLERS),$(PICS)/endoscope-$(c).txt)
$(PICS)/endoscope-%.txt: $(OUT)/sim/%.csv $(MESH) $(CL) $(DESIGN) $(RENDER) $(ENDOSCOPE_STAMP)
	@mkdir -p $(@D)
	$(TIMED) $(T)/endoscope-$*.s $(RENDER) --quiet --mesh $(MESH) --centreline $(CL) --trajectory $< \
	  --design $(DESIGN) --every $(ENDOSCOPE_EVERY) $(ENDOSCOPE_ARGS) --out $(PICS)/endoscope-$*
	cd $(PICS) && ls endoscope-$*/frame_*.png > $@

# The duct from outside with its centreline coloured by radius (endoproto-render --view overview).
ifeq ($(OVERVIEW),yes)
ALL += $(PICS)/overview.png
$(PICS)/overview.png: $(MESH) $(CL) $(RENDER) $(call stamp,overview,$(OVERVIEW_ARGS))
	@mkdir -p $(@D)
	$(TIMED) $(T)/overview.s $(RENDER) --quiet --view overview --mesh $(MESH) --centreline $(CL) $(OVERVIEW_ARGS) \
	  --out $@
endif

# The chain in the duct at SNAPSHOT_TIMES side by side, links coloured by contact force, for
# each simulation (endoproto-render --view overview --trajectory).
ifeq ($(SNAPSHOTS),yes)
SNAPSHOT_STAMP := $(call stamp,snapshots,$(SNAPSHOT_TIMES) $(SNAPSHOT_ARGS))
ALL += $(foreach c,$(CONTROLLERS),$(PICS)/snapshots-$(c).png)
$(PICS)/snapshots-%.png: $(OUT)/sim/%.csv $(MESH) $(CL) $(DESIGN) $(RENDER) $(SNAPSHOT_STAMP)
	@mkdir -p $(@D)
	$(TIMED) $(T)/snapshots-$*.s $(RENDER) --quiet --view overview --mesh $(MESH) --centreline $(CL) \
	  --trajectory $< --design $(DESIGN) --at $(SNAPSHOT_TIMES) $(SNAPSHOT_ARGS) --out $@
endif

# The moving duct's runs (DUCT_MOTION) seen the same way, the wall where it stood at each frame
# (the trajectory's wall columns; the specification for a grid sequence): static pattern rules,
# which take precedence over the pattern rules above.
ifneq ($(strip $(DUCT_MOTION)),)
MOVING_ENDOSCOPE := $(foreach c,$(CONTROLLERS),$(PICS)/endoscope-$(c)-moving.txt)
ALL += $(MOVING_ENDOSCOPE)
$(MOVING_ENDOSCOPE): $(PICS)/endoscope-%-moving.txt: $(OUT)/sim/%-moving.json $(MESH) $(CL) $(DESIGN) $(RENDER) \
    $(DUCT_MOTION) $(ENDOSCOPE_STAMP)
	@mkdir -p $(@D)
	$(TIMED) $(T)/endoscope-$*-moving.s $(RENDER) --quiet --mesh $(MESH) --centreline $(CL) \
	  --trajectory $(OUT)/sim/$*-moving.csv --duct-motion $(DUCT_MOTION) --design $(DESIGN) \
	  --every $(ENDOSCOPE_EVERY) $(ENDOSCOPE_ARGS) --out $(PICS)/endoscope-$*-moving
	cd $(PICS) && ls endoscope-$*-moving/frame_*.png > $@
ifeq ($(SNAPSHOTS),yes)
MOVING_SNAPSHOTS := $(foreach c,$(CONTROLLERS),$(PICS)/snapshots-$(c)-moving.png)
ALL += $(MOVING_SNAPSHOTS)
$(MOVING_SNAPSHOTS): $(PICS)/snapshots-%-moving.png: $(OUT)/sim/%-moving.json $(MESH) $(CL) $(DESIGN) $(RENDER) \
    $(DUCT_MOTION) $(SNAPSHOT_STAMP)
	@mkdir -p $(@D)
	$(TIMED) $(T)/snapshots-$*-moving.s $(RENDER) --quiet --view overview --mesh $(MESH) --centreline $(CL) \
	  --trajectory $(OUT)/sim/$*-moving.csv --duct-motion $(DUCT_MOTION) --design $(DESIGN) \
	  --at $(SNAPSHOT_TIMES) $(SNAPSHOT_ARGS) --out $@
endif
endif

# ---- The report -------------------------------------------------------------------------------
REPORT := $(OUT)/report.html
$(REPORT): $(ALL) $(MAKE_REPORT) $(CASE_FILE) \
    $(call stamp,report,$(CONTROLLERS) | $(LEVELS) | $(OPT_CONTROLLER) | $(DESIGN))
	$(PYTHON) $(MAKE_REPORT) --case $(CASE) --case-file $(CASE_FILE) --out $(OUT) --design $(DESIGN) \
	  --controllers '$(CONTROLLERS)' --levels '$(LEVELS)' --opt-controller $(OPT_CONTROLLER)

all: $(ALL) $(REPORT)

list:
	@printf '%s\n' $(ALL) $(REPORT)

# The live simulator on the case's duct (endoproto-navigate): open the URL it prints in a browser,
# Ctrl-C ends it. NAVIGATE_ARGS adds its flags, e.g. NAVIGATE_ARGS='--record out/session
# --duct-motion $(DUCT_MOTION)'.
NAVIGATE ?= $(BIN)/endoproto-navigate
NAVIGATE_ARGS ?=
navigate: $(MESH) $(GRID) $(CL) $(DESIGN)
	$(NAVIGATE) --grid $(GRID) --centreline $(CL) --mesh $(MESH) --design $(DESIGN) $(NAVIGATE_ARGS)

clean:
	rm -rf $(OUT)
