# A Y bifurcation with unequal branch radii (trunk 5 mm, branches 4 and 3 mm).
CASE_KIND := phantom
PHANTOM_ARGS := --shape y-bifurcation --size 128,128,160 --spacing 0.5 --radius 5 --radius2 4 --radius3 3 --noise 30 --seed 2
