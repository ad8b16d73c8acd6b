// Kernel benchmark on the dense packing of a real case: runs the given config through
// settling and consolidation once (saving that state to a checkpoint file, reused on
// later runs), then times the shear-phase step (ring moving, servo lid) and prints ns
// per particle-step, with the contact counts that explain it.
//
//   bench_shear_kernel CONFIG.toml [--set k=v ...] [--steps N] [--checkpoint FILE] [--and CONFIG.toml ...]
//
// With --and, the cells given run block by block in turn, and each prints its figures.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "shear/protocol.h"
#include "dem/world.h"
#include "config/case_config.h"
#include "servo/servo_wall.h"

using namespace cofsweep;

namespace {

std::vector<std::vector<double>*> state_arrays(dem::Particles& p) {
  return {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia};
}

void save(const std::string& path, dem::World& w, std::size_t lid) {
  std::ofstream out(path, std::ios::binary);
  const std::uint64_t n = w.particles().size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  for (auto* a : state_arrays(w.particles())) out.write(reinterpret_cast<const char*>(a->data()), n * sizeof(double));
  const dem::Vec3 d = w.mesh(lid).displacement();
  out.write(reinterpret_cast<const char*>(&d), sizeof d);
}

bool load(const std::string& path, dem::World& w, std::size_t lid) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  dem::Particles& p = w.particles();
  p.clear();
  for (std::uint64_t i = 0; i < n; ++i) p.add({0, 0, 0}, 1.0, 1.0);
  for (auto* a : state_arrays(p)) in.read(reinterpret_cast<char*>(a->data()), n * sizeof(double));
  dem::Vec3 d;
  in.read(reinterpret_cast<char*>(&d), sizeof d);
  w.mesh(lid).translate(d - w.mesh(lid).displacement());
  w.invalidate_neighbours();
  return static_cast<bool>(in);
}

// One cell under test: its state after consolidation, the servo, the timings.
struct KernelRun {
  shear::CaseParameters p;
  std::unique_ptr<shear::ShearCell> cell;
  std::unique_ptr<servo::ServoWall> servo;
  std::vector<double> ns;
  double contacts = 0, wall_contacts = 0;
  std::uint64_t builds0 = 0;
  long steps_done = 0;
};

bool setup(KernelRun& r, const std::string& config, const std::vector<std::string>& overrides, std::string checkpoint) {
  r.p = config::load_case_config(config, overrides).parameters;
  const shear::CaseParameters& p = r.p;
  if (checkpoint.empty()) checkpoint = "bench-checkpoint-" + std::to_string(std::hash<std::string>{}(config::to_toml(p))) + ".bin";
  r.cell = std::make_unique<shear::ShearCell>(shear::build_shear_cell(p));
  dem::World& w = *r.cell->world;
  if (!load(checkpoint, w, r.cell->lid)) {
    std::fprintf(stderr, "bench: no checkpoint %s, running settle + consolidation once\n", checkpoint.c_str());
    shear::CaseParameters q = p;
    q.shear_displacement_m = q.sample_interval_m;  // stop right after consolidation
    shear::run_shear_test(q, {}, [&](dem::World& done, const char* phase) {
      if (std::string(phase) == "consolidation") save(checkpoint, done, r.cell->lid);
    });
    if (!load(checkpoint, w, r.cell->lid)) return false;
  }
  r.servo = std::make_unique<servo::ServoWall>(r.cell->lid, dem::Vec3{0, 0, -1}, shear::lid_servo_settings(p));
  w.mesh(r.cell->bottom).velocity = {p.v_ring_m_s, 0, 0};
  for (int k = 0; k < 300; ++k) {  // warm-up: histories and lists rebuilt
    w.step();
    r.servo->update(w, p.time_step_s);
  }
  r.builds0 = w.statistics().neighbour_builds;
  return true;
}

void run_block(KernelRun& r, long block_steps) {
  dem::World& w = *r.cell->world;
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < block_steps; ++k) {
    w.step();
    r.servo->update(w, r.p.time_step_s);
    r.contacts += static_cast<double>(w.statistics().pair_contacts);
    r.wall_contacts += static_cast<double>(w.statistics().wall_contacts);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.ns.push_back(1e9 * seconds / (static_cast<double>(w.particles().size()) * static_cast<double>(block_steps)));
  r.steps_done += block_steps;
}

}  // namespace

int main(int argc, char** argv) {
  // Cells separated by --and run block by block in turn (each block timed alone), so
  // that they are compared under the same conditions of the machine.
  struct Spec {
    std::string config, checkpoint;
    std::vector<std::string> overrides;
  };
  std::vector<Spec> specs(1);
  long steps = 3000;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--set") && a + 1 < argc) specs.back().overrides.push_back(argv[++a]);
    else if (!std::strcmp(argv[a], "--steps") && a + 1 < argc) steps = std::stol(argv[++a]);
    else if (!std::strcmp(argv[a], "--checkpoint") && a + 1 < argc) specs.back().checkpoint = argv[++a];
    else if (!std::strcmp(argv[a], "--and")) specs.emplace_back();
    else specs.back().config = argv[a];
  }
  std::vector<KernelRun> runs(specs.size());
  for (std::size_t c = 0; c < specs.size(); ++c) {
    if (!setup(runs[c], specs[c].config, specs[c].overrides, specs[c].checkpoint)) return 1;
  }
  // Repeated blocks: the machine is a VM whose speed wanders; the fastest block is the
  // figure of the code, the median that of the machine as it was.
  const int blocks = 7;
  const long block_steps = std::max(1L, steps / blocks);
  for (int blk = 0; blk < blocks; ++blk) {
    for (auto& r : runs) run_block(r, block_steps);
  }
  for (auto& r : runs) {
    std::sort(r.ns.begin(), r.ns.end());
    const dem::World& w = *r.cell->world;
    const double n = static_cast<double>(w.particles().size());
    const double total_steps = static_cast<double>(r.steps_done);
    std::printf("shear kernel: %.0f particles, %d x %ld steps: %.1f ns per particle-step (median %.1f); per particle "
                "%.2f pair contacts, %.2f wall contacts; %llu rebuilds\n",
                n, blocks, block_steps, r.ns.front(), r.ns[r.ns.size() / 2], r.contacts / (n * total_steps),
                r.wall_contacts / (n * total_steps),
                static_cast<unsigned long long>(w.statistics().neighbour_builds - r.builds0));
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB
  double particles = 0;
  for (const auto& r : runs) particles += static_cast<double>(r.cell->world->particles().size());
  std::printf("memory: peak RSS %.1f MB, %.0f bytes per particle%s\n", peak_mb, peak_mb * 1048576.0 / particles,
              runs.size() > 1 ? " (all cells together)" : "");
  return 0;
}
