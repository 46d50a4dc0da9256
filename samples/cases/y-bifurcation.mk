# A Y bifurcation with unequal branch radii (trunk 5 mm, branches 4 and 3 mm).
CASE_KIND := phantom
PHANTOM_ARGS := --shape y-bifurcation --size 128,128,160 --spacing 0.5 --radius 5 --radius2 4 --radius3 3 --noise 30 --seed 2
SLICE_POINTS := source;bifurcations;arc:0.75
# 10 links of 5 mm: each 92 mm path from the source holds the chain.
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow agents
# A target 20 mm into the thinner (3 mm) branch. Pushed passively, the straight chain misses it
# (closest approach 13.5 mm, 74.9 mm pushed, peak 0.61 N against the wall); follow steers it into
# the thin branch and stops there (reached at 20.5 s, 61.4 mm in, peak 5.8 mN); the agents, which
# steer by contact alone, miss it too (peak 1.59 N). A push at 3 mm/s:
# at 8 mm/s the SMA joints (response about 0.4 s) bend too late and follow misses it as well.
SIM_ARGS := --duration 25 --insertion-speed 3 --target=-11.7,0,19.9
ENDOSCOPE_EVERY := 200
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
SNAPSHOT_TIMES := 5,10,15,20
