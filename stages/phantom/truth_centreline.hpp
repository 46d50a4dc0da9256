// The truth centreline of a phantom: its analytic tube axes sampled inside the volume (LPS, mm),
// with exact positions, radii r(s), unit tangents c'(s) and arc lengths from the source.
//
// Each tube is clipped to the box of voxel centres, so a branch starts or ends exactly where the
// curve crosses the volume border (found by bisection on the analytic curve), and is sampled at
// uniform arc-length steps of at most step_mm, end points included. One tube gives nodes
// {Source, End} and one branch. The Y gives nodes {Source, Bifurcation, End (branch 1), End
// (branch 2)} and branches trunk (0 -> 1), branch 1 (1 -> 2), branch 2 (1 -> 3); the branches'
// arc lengths continue from the trunk's length at the bifurcation point.
#pragma once

#include "formats/centreline.hpp"
#include "formats/image_geometry.hpp"
#include "stages/phantom/phantom_design.hpp"

namespace endoproto {

Centreline sample_truth_centreline(const PhantomDesign& design, const ImageGeometry& geometry, double step_mm);

}  // namespace endoproto
