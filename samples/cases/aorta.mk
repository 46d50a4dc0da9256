# Real contrast-enhanced MR angiogram of an abdominal aorta (VMTK test data). It is not shipped
# with endoproto: it is read from the shared data folder beside the checkout.
CASE_KIND := scan
INPUT := $(SHARED_DATA)/vmtk-aorta/aorta.mha
# Half-maximum edge of the bright lumen (background about 250, lumen median about 1850) after
# 1 mm smoothing, keeping the component through the deepest point of the reference lumen; Otsu
# (about 790) leaks into bright non-vascular tissue (tests/stages/devoxelise).
DEVOXELISE_ARGS := --iso 1050 --smooth 1 --seed=-218.85,-174.02,18.0
# The VMTK reference centreline's source and its two iliac ends (converted to LPS): the raw
# segmentation keeps the renal and lumbar stumps, whose blind ends the automatic search would
# take as targets.
CENTRELINE_ARGS := --source=-222.1,-175.9,21.7 --targets='-234.4,-101.3,29.0;-210.2,-103.0,31.7'
SLICE_POINTS := source;bifurcations;arc:0.8
# 10 links of 5 mm: each 80 mm path from the source holds the chain (the default 186 mm design
# is for the whole aorta and iliac arteries, longer than this scan).
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow agents
SIM_ARGS := --duration 6 --insertion-speed 8
ENDOSCOPE_EVERY := 50
# All three levels; the mechanical ones with small budgets (the optimiser's defaults, 16 x 10 and
# 12 x 8, take minutes): a level-2 evaluation costs about 0.6 s of CPU, a level-3 one 0.2 s.
LEVELS := 1 2 3
# The inspection target: 10 mm into the iliac branch towards patient right (45 mm from the source).
OPT_TARGET := --target=-226.0,-133.3,23.4
GA_ARGS := --population 40 --generations 30 --seed 1
GA_ARGS_2 := --population 8 --generations 3 --seed 1
GA_ARGS_3 := --population 8 --generations 3 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 1.5,3,4.5,6
