// What one shear-test case gives back: the time series of its phases, their timing and
// the scalars of the shear phase.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

namespace cofsweep::shear {

// Time series of one phase, one sample per row.
struct PhaseSeries {
  std::vector<double> time_s;
  std::vector<double> displacement_m;    // bottom ring displacement
  std::vector<double> shear_force_n;     // x force of the particles on top ring + lid
  std::vector<double> shear_stress_pa;   // shear_force / contact_area
  std::vector<double> contact_area_m2;   // circle-overlap area A_cell(displacement)
  std::vector<double> normal_force_n;    // z force of the particles on the lid
  std::vector<double> normal_stress_pa;  // normal_force / (pi r^2)
  std::vector<double> lid_position_m;    // z of the lid
  std::vector<double> kinetic_energy_j;
  std::vector<double> particle_count;
  [[nodiscard]] std::size_t size() const { return time_s.size(); }
};

struct PhaseTiming {
  std::uint64_t steps = 0;
  double wall_s = 0;
  double particle_steps = 0;  // sum over steps of the particle count
  [[nodiscard]] double ns_per_particle_step() const {
    return particle_steps > 0 ? 1e9 * wall_s / particle_steps : 0.0;
  }
};

// The yield point of one shear-to-failure stage: the sample of largest tau (as shear
// testers evaluate an interval) with its normal stress.
struct YieldPoint {
  double sigma_set_pa = 0;  // the stage's set point
  double sigma_pa = 0;      // sigma of the peak sample
  double tau_pa = 0;        // the largest tau of the stage
  double force_ratio = 0;   // F_s / F_n of that sample (no area correction)
  double displacement_m = 0;  // ring displacement of the peak since the stage started
  bool peak_passed = true;  // false: the stage ended at its displacement limit still rising
};

// The particles as a case leaves them (the end of the shear, or of the last
// shear-to-failure stage when the case has stages), ordered by particle id (the tag,
// stable across the engine's reordering). Kept in the archive (/case/<id>/final_packing,
// docs/formats.md); a few thousand particles, about 60 bytes each.
struct ParticlePacking {
  double time_s = 0;                   // simulated time of the state
  std::vector<std::uint32_t> id;       // particle tag
  std::vector<double> position_m;      // x, y, z of each particle, row by row (n x 3)
  std::vector<double> radius_m;        // n
  std::vector<double> velocity_m_s;    // n x 3
  std::vector<double> angular_velocity_rad_s;  // n x 3
  [[nodiscard]] std::size_t size() const { return radius_m.size(); }
};

struct CaseResult {
  PhaseSeries settle, consolidation, shear;
  // Shear to failure: one series per stage (the shearing part, after the lid settled at
  // the lower set point) and its yield point; empty without failure stages.
  std::vector<PhaseSeries> failure;
  std::vector<YieldPoint> yield_points;
  PhaseTiming failure_timing;
  PhaseTiming settle_timing, consolidation_timing, shear_timing;
  std::uint64_t n_particles = 0;  // at the start of the shear
  std::uint64_t steps = 0;        // all phases
  double wall_s = 0;
  double time_step_s = 0;
  double rayleigh_time_s = 0;
  bool settled = false;       // kinetic-energy criterion met (else stopped at settle_max_time_s)
  bool consolidated = false;  // sigma within tolerance (a case that misses it fails: always true here)
  // Scalars of the shear phase; "steady" = mean over the second half of the displacement.
  double tau_peak_pa = 0;
  double tau_steady_pa = 0;
  double sigma_steady_pa = 0;
  double force_ratio_steady = 0;  // mean shear force / mean normal force (no area correction)
  double lid_rise_m = 0;          // lid position at the end of shear - at its start
  // Largest step-to-step change of the lid force over the steady half, / F_set (the
  // servo's jitter; a period-2 limit cycle shows as tens of %).
  double lid_force_jitter = 0;
  // The servo's mean loop gain g G over the steady half (ServoWall::loop_gain: stable
  // below 2). Kept in memory for tests and reports; not in the archive or the journal.
  double lid_loop_gain = 0;
  // Is the steady window steady (observe::check_steady)? The drifts across it, and a peak
  // at the very end (still rising when the shear stopped).
  bool steady = false;
  double force_ratio_drift = 0;
  double force_ratio_drift_se = 0;  // the drift's standard error (NaN: not known, e.g. a journal of version 1)
  double lid_drift_dp = 0;
  bool peak_at_end = false;
  // Inertial number of the shear, with the shear rate v_ring / (kShearBandWidthDp d_p).
  double inertial_number = 0;
  // The final packing (empty for results not made by run_shear_test, e.g. synthetic ones).
  ParticlePacking final_packing;
};

// The shear band's width in particle diameters, for the shear rate of the inertial
// number (about ten diameters in a Jenike cell: GDR MiDi 2004; the figure is a convention,
// the inertial number is an order of magnitude).
inline constexpr double kShearBandWidthDp = 10.0;

// A case that cannot go on (diverged, particles lost, time limit); the message says what
// to change.
class CaseFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cofsweep::shear
