// A case result of realistic size made up at once (no DEM): what the master benchmark
// and the throughput test feed the master with.
#pragma once

#include <cstddef>
#include <utility>

#include "shear/case_parameters.h"
#include "shear/case_result.h"

namespace cofsweep::test {

inline shear::CaseResult synthetic_result(const shear::CaseParameters& p) {
  shear::CaseResult r;
  const auto samples = static_cast<std::size_t>(p.shear_displacement_m / p.sample_interval_m) + 1;
  for (auto* series : {&r.settle, &r.consolidation, &r.shear}) {
    for (std::size_t k = 0; k < samples; ++k) {
      const double x = static_cast<double>(k);
      series->time_s.push_back(1e-4 * x);
      series->displacement_m.push_back(p.sample_interval_m * x);
      series->shear_force_n.push_back(0.1 + 1e-3 * x);
      series->shear_stress_pa.push_back(1000 + x);
      series->contact_area_m2.push_back(7.8e-5);
      series->normal_force_n.push_back(0.157);
      series->normal_stress_pa.push_back(p.sigma_pre_pa);
      series->lid_position_m.push_back(0.005);
      series->kinetic_energy_j.push_back(1e-7);
      series->particle_count.push_back(1000);
    }
  }
  r.n_particles = 1000;
  r.steps = 1;
  r.tau_steady_pa = 1000;
  r.sigma_steady_pa = p.sigma_pre_pa;
  return r;
}

}  // namespace cofsweep::test
