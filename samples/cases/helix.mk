# The paper's story on a tortuous helical duct (1.25 turns of radius 20 mm and
# pitch 80 mm, curvature radius 28 mm, lumen radius 3 mm) at 0.5 mm voxels with MRI-like noise.
# Pushed passively, the chain bears on the outer wall of every turn; follow plans it onto the
# centreline and the agents bend it away from the wall where their sensors feel it.
# Measured (25 links pushed 160 mm at 10 mm/s): passive peak 42 mN, mean 20 mN; follow peak
# 26 mN, mean 8 mN; agents peak 28 mN, mean 10 mN (-34 %, -51 % against passive).
CASE_KIND := phantom
PHANTOM_ARGS := --shape helix --radius 3 --helix-radius 20 --pitch 80 --turns 1.25 --size 104,104,240 --spacing 0.5 --noise 25 --bias 0.1 --seed 5
# Lumen about 1000, background 100 (the phantom's defaults): the wall is at the 550 level.
DEVOXELISE_ARGS := --iso 550
SLICE_POINTS := source;arc:0.35;arc:0.7
DESIGN := $(TOP)/samples/designs/helix-25-links.json
CONTROLLERS := passive follow agents
SIM_ARGS := --duration 16 --insertion-speed 10
ENDOSCOPE_EVERY := 100
LEVELS := 1 2 3
# The inspection target: the duct axis 60 mm from the source, half a turn in, so that the
# mechanical levels' runs stay short (the whole case: 77 s on two cores, under load). The
# optimiser scores the head's way to this target only, while the chain's base is still outside the
# duct: its best design (14 links, 14 and 16 mm ones at the base), pushed the whole 160 mm in
# sim/optimised, jams when those long links enter the first turn (stalled at 116 mm, peak 4.2 N).
# A target 130 mm in frees it (no stall, peak 1.5 N) but takes the case to 3 minutes.
OPT_TARGET := --target=-3.4,19.7,-27.8
GA_ARGS := --population 16 --generations 8 --seed 1
GA_ARGS_2 := --population 8 --generations 3 --seed 1
GA_ARGS_3 := --population 8 --generations 3 --seed 1
OVERVIEW := yes
SNAPSHOTS := yes
SNAPSHOT_TIMES := 4,8,12,16
