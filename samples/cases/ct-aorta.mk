# Real contrast CT (TCIA Pancreatic-CT-CBCT-SEG, a DICOM series of 512 x 512 x 134 voxels): the
# descending thoracic and abdominal aorta, segmented from seeds where it lies against the spine
# and the heart and beside kidneys and veins as bright as itself. Not shipped: read from the
# shared data folder beside the checkout.
CASE_KIND := scan
INPUT := $(SHARED_DATA)/tcia-pancreas-ct/dicom
# Seven points on the aorta's axis (LPS mm), from the thoracic aorta (z 476, behind the left
# atrium) to above the bifurcation (z 206): each the centre of the lumen's half-maximum disc in
# its axial slice (slices 130, 110, 90, 70, 60, 50 and 40 from the bottom). The first is the
# centreline's source, the last its target.
SEEDS := $(TOP)/samples/seeds/ct-aorta.csv
SLICE_POINTS := source;arc:0.25;arc:0.5;arc:0.75
# 10 links of 5 mm and a short push: the case shows the segmentation and the chain entering; the
# default design (186 mm) would fill most of this 270 mm duct.
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow
SIM_ARGS := --duration 4 --insertion-speed 8
ENDOSCOPE_EVERY := 50
# The geometric level only, with a small budget: the case is about the scan.
LEVELS := 1
OPT_TARGET := --target-branch 0
GA_ARGS := --population 16 --generations 8 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 1,2,3,4
