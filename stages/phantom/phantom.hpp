// endoproto_phantom: synthetic MRI-like duct phantoms with known truth, made in memory (no file
// I/O here; endoproto-phantom writes them). A phantom is a Volume (LPS, mm, identity direction,
// centred on the origin) and its truth Centreline (LPS, mm). See phantom_params.hpp for the
// shapes and the intensity model, truth_centreline.hpp for the truth's sampling and topology.
#pragma once

#include "formats/centreline.hpp"
#include "formats/volume.hpp"
#include "stages/phantom/phantom_design.hpp"
#include "stages/phantom/phantom_params.hpp"

namespace endoproto {

struct Phantom {
  Volume volume;
  Centreline truth;
  PhantomDesign design;  // the analytic tubes and the shape parameters actually used
};

// Validates the parameters (std::invalid_argument "FIELD: what", FormatError for a grid beyond
// ReadLimits), designs the shape for the grid, renders the volume and samples the truth.
Phantom make_phantom(const PhantomParams& params);

}  // namespace endoproto
