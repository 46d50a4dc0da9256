# The default sample, the paper's story: a smooth S-shaped duct, 0.5 mm voxels, MRI-like noise
# and bias, still and breathing. Pushed passively, the chain loads the wall in both bends; follow
# plans it onto the centreline and keeps nearly clear of the still wall; the agents bend it away
# where their sensors feel the wall. Breathing (the duct displaced along z by 10 mm over 4 s,
# samples/motions/breathing-z-10mm.json), follow still plans on the duct as imaged and loads the
# wall, the agents relieve it. A short chain, a 6 s push and small GA budgets keep the whole case
# to a few minutes on two cores.
CASE_KIND := phantom
PHANTOM_ARGS := --shape s-tube --size 96,96,128 --spacing 0.5 --radius 4 --noise 30 --bias 0.1 --seed 1
SLICE_POINTS := arc:0.15;arc:0.5
# 10 links of 5 mm: the 72 mm duct holds the chain (the default design is 186 mm long).
DESIGN := $(TOP)/samples/designs/short-10-links.json
CONTROLLERS := passive follow agents
SIM_ARGS := --duration 6 --insertion-speed 8
# Each controller also runs in the breathing duct (sim/<controller>-moving.{csv,json}).
DUCT_MOTION := $(TOP)/samples/motions/breathing-z-10mm.json
ENDOSCOPE_EVERY := 50
# All three levels; the mechanical ones with small budgets (the optimiser's defaults, 16 x 10 and
# 12 x 8, take minutes): a level-2 evaluation costs about 0.6 s of CPU, a level-3 one 0.2 s.
LEVELS := 1 2 3
# The inspection target: the duct axis 45 mm from the source, between the two bends, so that the
# optimised chain still fits in the duct for its simulation.
OPT_TARGET := --target 6.8,0,6.1
GA_ARGS := --population 16 --generations 8 --seed 1
GA_ARGS_2 := --population 8 --generations 3 --seed 1
GA_ARGS_3 := --population 8 --generations 3 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 1.5,3,4.5,6
