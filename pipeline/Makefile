# The endoproto pipeline: every artefact of a case is a target under out/<case>/, rebuilt only
# when an executable it uses or a parameter that affects it changes.
#
#   make -C pipeline CASE=s-tube            all artefacts of samples/cases/s-tube.mk
#   make -C pipeline CASE=aorta -j2         the real MR angiogram case
#   make -C pipeline CASE=s-tube clean
#
# A case file (samples/cases/<case>.mk, or CASE_FILE=path) sets the variables documented in
# samples/cases/README.md.

CASE ?= s-tube
TOP := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
CASE_FILE ?= $(TOP)/samples/cases/$(CASE).mk
BIN ?= $(TOP)/build/bin
OUT ?= $(TOP)/out/$(CASE)
SHARED_DATA ?= $(abspath $(TOP)/../shared/data)

ifeq ($(wildcard $(CASE_FILE)),)
$(error no case file $(CASE_FILE): choose CASE among $(basename $(notdir $(wildcard $(TOP)/samples/cases/*.mk))))
endif
include $(CASE_FILE)

# A failed recipe must not leave a target that a later make would take as up to date.
.DELETE_ON_ERROR:
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

PHANTOM := $(BIN)/endoproto-phantom
CONVERT := $(BIN)/endoproto-convert

# Parameter stamps: params/<name> holds the parameter text and is rewritten only when it
# changes, so a target that depends on it reruns exactly when its parameters change.
$(shell mkdir -p $(OUT)/params)
define stamp
$(shell f='$(OUT)/params/$(1)'; v='$(strip $(2))'; [ -f "$$f" ] && [ "$$(cat "$$f")" = "$$v" ] || printf '%s\n' "$$v" > "$$f")$(OUT)/params/$(1)
endef

VOLUME := $(OUT)/volume.mha
ALL := $(VOLUME) $(OUT)/volume.nrrd $(OUT)/volume.nii.gz

# The first rule is the default goal; its prerequisites are filled in at the end of the file.
.PHONY: default all clean
default: all

ifeq ($(CASE_KIND),phantom)
ALL += $(OUT)/truth.vtp $(OUT)/truth.csv $(OUT)/truth.mrk.json
$(VOLUME) $(OUT)/truth.vtp $(OUT)/truth.csv &: $(PHANTOM) $(call stamp,phantom,$(PHANTOM_ARGS))
	$(PHANTOM) $(PHANTOM_ARGS) --out $(VOLUME) --truth $(OUT)/truth

$(OUT)/truth.mrk.json: $(OUT)/truth.vtp $(CONVERT)
	$(CONVERT) $< $@
else ifeq ($(CASE_KIND),scan)
INPUT_PATH := $(INPUT)
ifeq ($(wildcard $(INPUT_PATH)),)
$(error case $(CASE): input $(INPUT_PATH) is missing; put the scan there or set INPUT=path)
endif
$(VOLUME): $(INPUT_PATH) $(CONVERT)
	$(CONVERT) $(INPUT_PATH) $@
else
$(error case $(CASE): CASE_KIND must be phantom or scan)
endif

$(OUT)/volume.nrrd $(OUT)/volume.nii.gz: $(OUT)/volume.%: $(VOLUME) $(CONVERT)
	$(CONVERT) $< $@

all: $(ALL)

clean:
	rm -rf $(OUT)
