#include "ensemble/case_execution.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <stdexcept>
#include <string>

#include "config/schema.h"

namespace cofsweep::ensemble {

namespace {

class CaseInterrupted : public std::runtime_error {
 public:
  CaseInterrupted() : std::runtime_error("interrupted") {}
};

extern "C" void on_interrupt(int) { interrupt_flag().store(true); }

// A worker's line to stderr in one write(): the workers share their launcher's stderr, and
// a line streamed piece by piece interleaves with another rank's (a test once read "case
// case 000000: ...\n000001: ..."). One write of at most PIPE_BUF bytes to a pipe is atomic.
void print_line(const std::string& line) {
  std::cerr.flush();
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t w = ::write(STDERR_FILENO, line.data() + done, line.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    done += static_cast<std::size_t>(w);
  }
}

bool all_finite(const shear::PhaseSeries& s) {
  for (const auto* v : {&s.time_s, &s.displacement_m, &s.shear_force_n, &s.shear_stress_pa, &s.normal_force_n,
                        &s.normal_stress_pa, &s.lid_position_m, &s.kinetic_energy_j}) {
    for (double x : *v)
      if (!std::isfinite(x)) return false;
  }
  return true;
}

struct CaseSnapshots {
  store::SnapshotOptions options;
  std::string folder;
};

CaseSnapshots& case_snapshots() {
  static CaseSnapshots settings;
  return settings;
}

std::string& checkpoint_folder() {
  static std::string folder;
  return folder;
}
bool& checkpoint_resume() {
  static bool resume = false;
  return resume;
}
double& checkpoint_every_s() {
  static double every_s = kDefaultCheckpointEveryS;
  return every_s;
}

constexpr const char* kCheckpointHeader = "cofsweep-case-checkpoint 1\n";

// The file: the header, the length and text of the case's resolved parameters, the
// protocol's bytes.
std::optional<shear::ProtocolCheckpoint> read_case_checkpoint(const std::string& path, const std::string& key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string header = kCheckpointHeader;
  if (all.compare(0, header.size(), header) != 0) return std::nullopt;
  std::size_t at = header.size();
  std::uint64_t length = 0;
  if (all.size() < at + sizeof length) return std::nullopt;
  std::copy_n(all.data() + at, sizeof length, reinterpret_cast<char*>(&length));
  at += sizeof length;
  if (all.size() < at + length || all.compare(at, length, key) != 0) return std::nullopt;
  return shear::ProtocolCheckpoint{all.substr(at + length)};
}

void write_case_checkpoint(const std::string& path, const std::string& key, const shear::ProtocolCheckpoint& c) {
  std::error_code error;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), error);
  const std::string partial = path + ".partial-" + std::to_string(::getpid());
  bool written = false;
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    const std::uint64_t length = key.size();
    out << kCheckpointHeader;
    out.write(reinterpret_cast<const char*>(&length), sizeof length);
    out << key << c.bytes;
    out.flush();
    written = static_cast<bool>(out);
  }
  if (written) std::filesystem::rename(partial, path, error);
  if (!written || error) {
    std::filesystem::remove(partial, error);
    print_line("cofsweep: could not write the case checkpoint " + path +
               " (the case goes on; a --resume would start it anew)\n");
  }
}

}  // namespace

void set_case_checkpoints(const std::string& folder, bool resume, double every_s) {
  checkpoint_folder() = folder;
  checkpoint_resume() = resume;
  checkpoint_every_s() = every_s;
}

std::string case_checkpoint_path(const std::string& folder, const std::string& case_id) {
  return (std::filesystem::path(folder) / (case_id + ".ckpt")).string();
}

void set_case_snapshots(const store::SnapshotOptions& options, const std::string& folder) {
  case_snapshots() = {options, folder};
}

std::atomic<bool>& interrupt_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}

void install_interrupt_handlers() {
  std::signal(SIGTERM, on_interrupt);
  std::signal(SIGINT, on_interrupt);
}

void check_result_finite(const shear::CaseResult& r) {
  if (!all_finite(r.settle) || !all_finite(r.consolidation) || !all_finite(r.shear)) {
    throw shear::CaseFailure("non-finite values in the result series: the case diverged; lower numerics.time_step_s");
  }
}

CaseOutcome execute_case(std::uint64_t index, const std::string& case_id, const shear::CaseParameters& p) {
  CaseOutcome out;
  out.index = index;
  std::string checkpoint_path, key;
  try {
    const auto interruptible = [](const shear::Progress&) {
      if (interrupt_flag().load()) throw CaseInterrupted();
    };
    const CaseSnapshots& snapshots = case_snapshots();
    shear::CheckpointOptions checkpoint;
    std::optional<shear::ProtocolCheckpoint> saved;
    if (!checkpoint_folder().empty()) {
      checkpoint_path = case_checkpoint_path(checkpoint_folder(), case_id);
      key = config::to_toml(p);
      if (checkpoint_resume()) saved = read_case_checkpoint(checkpoint_path, key);
      if (saved) {
        if (const std::string why = shear::checkpoint_unreadable_because(*saved); !why.empty()) {
          print_line("case " + case_id + ": its checkpoint " + checkpoint_path + " cannot be continued (" + why +
                     "): the case starts again from scratch\n");
          saved.reset();
        }
      }
      if (saved) {
        checkpoint.resume = &*saved;
        print_line("case " + case_id + ": continued from its checkpoint " +
                   shear::describe(shear::checkpoint_position(*saved)) + " (" + checkpoint_path + ")\n");
      }
      // A continued case goes on writing them: it may be killed again.
      checkpoint.write = [&](const shear::ProtocolCheckpoint& c) { write_case_checkpoint(checkpoint_path, key, c); };
      checkpoint.every_s = checkpoint_every_s();
      checkpoint.requested = [] { return interrupt_flag().load(); };
    }
    if (snapshots.options.enabled) {
      store::SnapshotWriter writer(snapshots.folder, case_id);
      out.result = shear::run_shear_test(p, interruptible, writer.phase_hook(),
                                         writer.shear_watch(snapshots.options.every_m), checkpoint);
    } else {
      out.result = shear::run_shear_test(p, interruptible, {}, {}, checkpoint);
    }
    check_result_finite(out.result);
    out.ok = true;
  } catch (const CaseInterrupted&) {
    out.interrupted = true;
    out.message = "interrupted";
  } catch (const std::exception& e) {
    out.message = e.what();
  }
  // Finished or failed for good: its checkpoint has served. Interrupted: kept for --resume.
  if (!out.interrupted && !checkpoint_path.empty()) {
    std::error_code ignored;
    std::filesystem::remove(checkpoint_path, ignored);
  }
  return out;
}

}  // namespace cofsweep::ensemble
