// The small, soft case of the shear tests: a 10 d_p cell, ~350 particles, 0.6 mm of
// shear, a few seconds per run.
#pragma once

#include "shear/case_parameters.h"

namespace cofsweep::shear {

inline CaseParameters small_case() {
  CaseParameters p;
  p.cell.cell_diameter_m = 5e-3;
  p.cell.ring_height_m = 1.25e-3;
  p.cell.top_ring_top_m = 10e-3;
  p.cell.flange_width_m = 1e-3;
  p.cell.lid_start_height_m = 8e-3;
  p.cell.segments = 32;
  p.particle_count = 350;
  p.settle_min_time_s = 0.01;
  p.settle_max_time_s = 0.2;
  p.consolidate_min_time_s = 0.005;
  p.consolidate_max_time_s = 0.05;
  p.shear_displacement_m = 6e-4;
  p.sample_interval_m = 2e-5;
  return p;
}

}  // namespace cofsweep::shear
