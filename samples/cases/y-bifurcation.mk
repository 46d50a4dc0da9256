# A Y bifurcation with unequal branch radii (trunk 5 mm, branches 4 and 3 mm).
CASE_KIND := phantom
PHANTOM_ARGS := --shape y-bifurcation --size 128,128,160 --spacing 0.5 --radius 5 --radius2 4 --radius3 3 --noise 30 --seed 2
SLICE_POINTS := source;bifurcations;arc:0.75
# 10 links of 5 mm: each 92 mm path from the source holds the chain.
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow agents
SIM_ARGS := --duration 6 --insertion-speed 8
ENDOSCOPE_EVERY := 50
LEVELS := 1
# The inspection target: 25 mm into the 4 mm branch (65 mm from the source).
OPT_TARGET := --target 12.6,0,20.9
GA_ARGS := --population 24 --generations 12 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 1.5,3,4.5,6
