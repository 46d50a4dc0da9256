# The default sample: a smooth S-shaped duct, 0.5 mm voxels, MRI-like noise and bias.
CASE_KIND := phantom
PHANTOM_ARGS := --shape s-tube --size 96,96,128 --spacing 0.5 --radius 4 --noise 30 --bias 0.1 --seed 1
