# A Y bifurcation with unequal branch radii (trunk 5 mm, branches 4 and 3 mm).
CASE_KIND := phantom
PHANTOM_ARGS := --shape y-bifurcation --size 128,128,160 --spacing 0.5 --radius 5 --radius2 4 --radius3 3 --noise 30 --seed 2
SLICE_POINTS := source;bifurcations;arc:0.75
# 10 links of 5 mm: each 92 mm path from the source holds the chain.
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow agents
SIM_ARGS := --duration 6 --insertion-speed 8
ENDOSCOPE_EVERY := 50
# All three levels; the mechanical ones with small budgets (the optimiser's defaults, 16 x 10 and
# 12 x 8, take minutes): a level-2 evaluation costs about 0.6 s of CPU, a level-3 one 0.2 s.
LEVELS := 1 2 3
# The inspection target: 25 mm into the 4 mm branch (65 mm from the source).
OPT_TARGET := --target 12.6,0,20.9
GA_ARGS := --population 24 --generations 12 --seed 1
GA_ARGS_2 := --population 8 --generations 3 --seed 1
GA_ARGS_3 := --population 8 --generations 3 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 1.5,3,4.5,6
