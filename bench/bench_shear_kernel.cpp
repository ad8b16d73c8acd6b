// Kernel benchmark on the dense packing of a real case: runs the given config through
// settling and consolidation once (saving that state to a checkpoint file, reused on
// later runs), then times the shear-phase step (ring moving, servo lid) and prints ns
// per particle-step, with the contact counts that explain it.
//
//   bench_shear_kernel CONFIG.toml [--set k=v ...] [--steps N] [--checkpoint FILE]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "dem/shear_test.h"
#include "dem/world.h"
#include "io/config.h"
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

}  // namespace

int main(int argc, char** argv) {
  std::string config;
  std::vector<std::string> overrides;
  std::string checkpoint;
  long steps = 3000;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--set") && a + 1 < argc) overrides.push_back(argv[++a]);
    else if (!std::strcmp(argv[a], "--steps") && a + 1 < argc) steps = std::stol(argv[++a]);
    else if (!std::strcmp(argv[a], "--checkpoint") && a + 1 < argc) checkpoint = argv[++a];
    else config = argv[a];
  }
  const dem::CaseParameters p = io::load_case_config(config, overrides).parameters;
  if (checkpoint.empty()) checkpoint = "bench-checkpoint-" + std::to_string(std::hash<std::string>{}(io::to_toml(p))) + ".bin";

  dem::ShearCell cell = dem::build_shear_cell(p);
  dem::World& w = *cell.world;
  if (!load(checkpoint, w, cell.lid)) {
    std::fprintf(stderr, "bench: no checkpoint %s, running settle + consolidation once\n", checkpoint.c_str());
    dem::CaseParameters q = p;
    q.shear_displacement_m = q.sample_interval_m;  // stop right after consolidation
    dem::run_shear_test(q, {}, [&](dem::World& done, const char* phase) {
      if (std::string(phase) == "consolidation") save(checkpoint, done, cell.lid);
    });
    if (!load(checkpoint, w, cell.lid)) return 1;
  }
  const double dt = p.time_step_s;
  servo::ServoWall servo(cell.lid, {0, 0, -1}, p.sigma_pre_pa * 3.141592653589793 * p.cell.radius_m() * p.cell.radius_m(),
                         p.servo_max_speed_m_s, p.servo_kp, p.servo_ki_per_s, p.servo_kd_s);
  w.mesh(cell.bottom).velocity = {p.v_ring_m_s, 0, 0};
  for (int k = 0; k < 300; ++k) {  // warm-up: histories and lists rebuilt
    w.step();
    servo.update(w, dt);
  }
  // Repeated blocks: the machine is a VM whose speed wanders; the fastest block is the
  // figure of the code, the median that of the machine as it was.
  const int blocks = 7;
  const long block_steps = std::max(1L, steps / blocks);
  std::vector<double> ns;
  const auto builds0 = w.statistics().neighbour_builds;
  double contacts = 0, wall_contacts = 0;
  for (int blk = 0; blk < blocks; ++blk) {
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < block_steps; ++k) {
      w.step();
      servo.update(w, dt);
      contacts += static_cast<double>(w.statistics().pair_contacts);
      wall_contacts += static_cast<double>(w.statistics().wall_contacts);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ns.push_back(1e9 * seconds / (static_cast<double>(w.particles().size()) * block_steps));
  }
  std::sort(ns.begin(), ns.end());
  const double n = static_cast<double>(w.particles().size());
  const double total_steps = static_cast<double>(blocks * block_steps);
  std::printf("shear kernel: %.0f particles, %d x %ld steps: %.1f ns per particle-step (median %.1f); per particle "
              "%.2f pair contacts, %.2f wall contacts; %llu rebuilds\n",
              n, blocks, block_steps, ns.front(), ns[ns.size() / 2], contacts / (n * total_steps),
              wall_contacts / (n * total_steps),
              static_cast<unsigned long long>(w.statistics().neighbour_builds - builds0));
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB
  std::printf("memory: peak RSS %.1f MB, %.0f bytes per particle\n", peak_mb, peak_mb * 1048576.0 / n);
  return 0;
}
