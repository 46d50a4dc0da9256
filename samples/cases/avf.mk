# Surface model of an arteriovenous fistula (FNNDSC test data, a third-party legacy VTK surface
# in RAS mm, open where it leaves the field of view), with the MR volume it was made from for the
# report's slices. Neither is shipped with endoproto: both are read from the shared data folder
# beside the checkout.
CASE_KIND := model
MODEL := $(SHARED_DATA)/fnndsc-avf-mr/avf.vtk
INPUT := $(SHARED_DATA)/fnndsc-avf-mr/avf_float_32.nrrd
DEVOXELISE_ARGS := --input-frame ras --grid-spacing 0.4
SLICE_POINTS := source;arc:0.5
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow
SIM_ARGS := --duration 3 --insertion-speed 8
ENDOSCOPE_EVERY := 100
LEVELS := 1 2
GA_ARGS := --population 16 --generations 8 --seed 1
GA_ARGS_2 := --population 6 --generations 2 --seed 1
SNAPSHOT_TIMES := 1,2,3
# From the widest opening at the field of view's edge (y = +33 mm) along the main vessel to its
# far end (62 mm, radius 1.2 to 2.9 mm); the automatic search also takes the side branches,
# where the centreline leaves the thinnest of them.
CENTRELINE_ARGS := --source=13.56,32.19,-4.56 --targets=8.80,-23.18,2.60
