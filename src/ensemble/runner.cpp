#include "ensemble/runner.h"

#include <sys/resource.h>

#include <algorithm>
#include <boost/mpi/collectives.hpp>
#include <boost/serialization/string.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "common/input_error.h"
#include "ensemble/case_execution.h"
#include "store/serialization.h"
#include "store/sweep_archive.h"

namespace cofsweep::ensemble {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kFromWorker = 1;
constexpr int kToWorker = 2;

struct WorkerReport {
  bool has_outcome = false;
  CaseOutcome outcome;
  template <class Archive>
  void serialize(Archive& ar, unsigned /*version*/) {
    ar& has_outcome;
    if (has_outcome) ar& outcome;
  }
};

struct Assignment {
  bool stop = true;
  std::uint64_t index = 0;
  std::string case_id;
  shear::CaseParameters parameters;
  template <class Archive>
  void serialize(Archive& ar, unsigned /*version*/) {
    ar& stop;
    if (!stop) ar& index& case_id& parameters;
  }
};

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string clock_text(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

// The master's bookkeeping: what is to do, what runs where, and the archive.
class Master {
 public:
  Master(const config::SweepSpec& spec, const RunOptions& options, int workers)
      : spec_(spec), options_(options), workers_(workers), source_(options.source) {
    if (!source_) {
      for (auto& c : config::expand_cases(spec)) {
        if (static_cast<int>(c.index % options.shard_count) == options.shard_index) cases_.push_back(std::move(c));
      }
    }
    const store::ArchiveLayout layout = store::standard_layout(config::swept_columns(spec));
    // What a new archive holds: for a resume whose archive was never written (a disk
    // that filled first), made anew with the journal's results.
    store::SweepArchive::FreshArchive fresh{.layout = layout, .rows = {}};
    for (const auto& c : cases_) {
      store::CaseRow row;
      row.case_id = c.case_id;
      store::set_parameters(row, layout, c.parameters);
      fresh.rows.push_back(std::move(row));
    }
    if (options.resume && source_) {
      // An adaptive run's done cases stay; the others are superseded (the source
      // proposes anew from what is done). Their parameters are the base case's: they
      // are never run again.
      archive_.emplace(store::SweepArchive::resume(options.output, spec.config_text, spec.commit_interval_s, &fresh));
      for (std::size_t k = 0; k < archive_->rows().size(); ++k) {
        cases_.push_back({.index = k, .case_id = archive_->rows()[k].case_id, .parameters = spec.base});
        if (archive_->rows()[k].status != store::CaseStatus::Done &&
            archive_->rows()[k].status != store::CaseStatus::Failed) {
          store::CaseRow row = archive_->rows()[k];
          row.message = "superseded: not done when the run was resumed";
          archive_->record_failed(k, row);
        }
      }
    } else if (options.resume) {
      archive_.emplace(store::SweepArchive::resume(options.output, spec.config_text, spec.commit_interval_s, &fresh));
      if (archive_->rows().size() != cases_.size()) {
        throw InputError(options.output, 0,
                         "the archive holds " + std::to_string(archive_->rows().size()) +
                             " cases, this sweep (and shard) has " + std::to_string(cases_.size()));
      }
    } else {
      archive_.emplace(store::SweepArchive::create(options.output, spec.config_text, layout, fresh.rows, options.force,
                                                   spec.commit_interval_s));
    }
    if (options.commit_written) archive_->set_commit_observer(options.commit_written);
    // The longest cases first, so that the last ones to finish are short.
    std::vector<std::size_t> order;
    for (std::size_t k = 0; k < cases_.size(); ++k) {
      if (archive_->rows()[k].status != store::CaseStatus::Done)
        order.push_back(k);
      else
        ++done_;
    }
    if (!source_) {
      std::stable_sort(order.begin(), order.end(),
                       [&](std::size_t a, std::size_t b) { return cases_[a].expected_cost > cases_[b].expected_cost; });
      todo_.assign(order.begin(), order.end());
    }
    attempts_.assign(cases_.size(), 0);
    skipped_ = done_;
    if (!options_.quiet) {
      std::cerr << "sweep " << spec.name << ": " << cases_.size() << " cases" << (options.resume ? ", resuming: " : "")
                << (options.resume ? std::to_string(skipped_) + " done already" : "") << ", " << workers_
                << (workers_ == 1 ? " worker" : " workers") << ", archive " << options.output << "\n";
    }
  }

  // A case to run; an adaptive source is asked for more when none is pending.
  [[nodiscard]] bool has_work(std::size_t idle_workers = 1) {
    if (interrupt_flag().load()) return false;
    if (todo_.empty() && source_ && !source_->finished()) add_cases(source_->more_cases(cases_.size(), idle_workers));
    return !todo_.empty();
  }
  // No case is pending or running and none will come: the workers can go home.
  [[nodiscard]] bool exhausted() const { return todo_.empty() && running_ == 0; }
  [[nodiscard]] bool adaptive() const { return source_ != nullptr; }

  // The next case to run (slot is the local position in cases_).
  std::size_t take() {
    const std::size_t k = todo_.front();
    todo_.pop_front();
    ++attempts_[k];
    ++running_;
    archive_->mark_running(k);
    return k;
  }
  const config::SweepCase& case_at(std::size_t k) const { return cases_[k]; }

  void add_cases(std::vector<config::SweepCase> added) {
    if (added.empty()) return;
    const store::ArchiveLayout& layout = archive_->layout();
    std::vector<store::CaseRow> rows;
    for (const auto& c : added) {
      if (c.index != cases_.size() + rows.size()) throw std::logic_error("a case source numbered its cases wrongly");
      store::CaseRow row;
      row.case_id = c.case_id;
      store::set_parameters(row, layout, c.parameters);
      rows.push_back(std::move(row));
    }
    archive_->add_rows(rows);
    for (auto& c : added) {
      todo_.push_back(cases_.size());
      cases_.push_back(std::move(c));
      attempts_.push_back(0);
    }
  }

  void finish(std::size_t k, const CaseOutcome& outcome) {
    --running_;
    store::CaseRow row = archive_->rows()[k];
    if (outcome.ok) {
      row.message.clear();
      const auto& r = outcome.result;
      store::set_result_scalars(row, r);
      archive_->record_done(k, row, cases_[k].parameters, r);
      if (source_) source_->on_done(cases_[k], r);
      ++done_;
      case_seconds_ += r.wall_s;
      ++timed_cases_;
    } else if (outcome.interrupted) {
      archive_->mark_pending(k);
    } else if (attempts_[k] <= spec_.retries) {
      todo_.push_front(k);  // retry at once
      archive_->mark_pending(k);
      if (!options_.quiet)
        std::cerr << "case " << cases_[k].case_id << " failed (" << outcome.message << "), retrying\n";
    } else {
      row.message = outcome.message;
      archive_->record_failed(k, row);
      if (source_) source_->on_failed(cases_[k], outcome.message);
      ++failed_;
      if (!options_.quiet) std::cerr << "case " << cases_[k].case_id << " failed: " << outcome.message << "\n";
    }
  }

  void tick() {
    if (archive_->commit_due()) archive_->commit();
    if (options_.quiet) return;
    const auto now = Clock::now();
    if (printed_ && now - last_print_ < std::chrono::seconds(5)) return;
    last_print_ = now;
    printed_ = true;
    print_progress();
  }

  void print_progress() const {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const std::size_t new_done = done_ - skipped_;
    std::string eta = "?";
    if (timed_cases_ > 0) {
      const double per_case = case_seconds_ / static_cast<double>(timed_cases_);
      const double left = static_cast<double>(todo_.size() + running_) * per_case / std::max(1, workers_);
      eta = clock_text(left);
    }
    std::fprintf(stderr, "sweep %s: %zu/%zu done, %zu failed, %zu running | %s elapsed, ETA %s\n", spec_.name.c_str(),
                 done_, cases_.size(), failed_, running_, clock_text(elapsed).c_str(), eta.c_str());
    (void)new_done;
  }

  RunSummary close() {
    archive_->commit();
    RunSummary s;
    for (const auto& row : archive_->rows()) {
      if (row.status == store::CaseStatus::Done)
        ++s.done;
      else if (row.status == store::CaseStatus::Failed)
        ++s.failed;
      else
        ++s.pending;
    }
    s.interrupted = interrupt_flag().load();
    s.wall_s = std::chrono::duration<double>(Clock::now() - start_).count();
    s.master_cpu_s = cpu_seconds() - cpu_start_ - own_case_cpu_s_;
    if (!options_.quiet) print_progress();
    archive_.reset();
    return s;
  }

  void add_own_case_cpu(double s) { own_case_cpu_s_ += s; }
  [[nodiscard]] CaseOutcome execute(std::uint64_t index, const std::string& id, const shear::CaseParameters& p) const {
    return options_.execute(index, id, p);
  }

  // SIGTERM/SIGINT: the cases still running go back to pending and the archive is
  // committed at once, so it is complete even if the job is killed while the workers
  // finish or abandon their cases.
  void on_interrupt(const std::map<int, std::size_t>& running) {
    for (const auto& [rank, k] : running) archive_->mark_pending(k);
    archive_->commit();
    if (!options_.quiet)
      std::cerr << "sweep " << spec_.name << ": interrupted, archive committed; stopping the workers\n";
  }

 private:
  const config::SweepSpec& spec_;
  RunOptions options_;
  int workers_;
  std::vector<config::SweepCase> cases_;
  std::optional<store::SweepArchive> archive_;
  std::deque<std::size_t> todo_;
  std::vector<int> attempts_;
  std::size_t done_ = 0, failed_ = 0, running_ = 0, skipped_ = 0;
  double case_seconds_ = 0;
  std::size_t timed_cases_ = 0;
  Clock::time_point start_ = Clock::now();
  double cpu_start_ = cpu_seconds();
  double own_case_cpu_s_ = 0;
  CaseSource* source_ = nullptr;
  Clock::time_point last_print_{};
  bool printed_ = false;
};

RunSummary run_master(const boost::mpi::communicator& world, Master& master) {
  if (world.size() == 1) {
    while (master.has_work()) {
      const std::size_t k = master.take();
      const auto& c = master.case_at(k);
      const double cpu0 = cpu_seconds();
      const CaseOutcome outcome = master.execute(c.index, c.case_id, c.parameters);
      master.add_own_case_cpu(cpu_seconds() - cpu0);
      master.finish(k, outcome);
      master.tick();
    }
    return master.close();
  }

  std::map<int, std::size_t> running;  // worker rank -> local case
  std::deque<int> waiting;             // idle workers of an adaptive run, held until it has a case
  int active = world.size() - 1;
  auto assign = [&](int rank) {
    const std::size_t k = master.take();
    const auto& c = master.case_at(k);
    Assignment next;
    next.stop = false;
    next.index = c.index;
    next.case_id = c.case_id;
    next.parameters = c.parameters;
    running[rank] = k;
    world.send(rank, kToWorker, next);
  };
  auto send_home = [&](int rank) {
    world.send(rank, kToWorker, Assignment{});
    --active;
  };
  auto idle_sleep = std::chrono::microseconds(50);
  auto last_message = Clock::now();
  bool interrupt_handled = false;
  Clock::time_point give_up;
  while (active > 0) {
    if (interrupt_flag().load() && !interrupt_handled) {
      master.on_interrupt(running);
      interrupt_handled = true;
      give_up = Clock::now() + std::chrono::seconds(5);
    }
    if (interrupt_handled && Clock::now() > give_up) {
      // A worker that did not see the signal is still in its case: end the job.
      const RunSummary summary = master.close();
      std::cerr << "cofsweep: interrupted: " << summary.pending << " cases left pending; continue with --resume\n";
      world.abort(3);
    }
    if (auto status = world.iprobe(boost::mpi::any_source, kFromWorker)) {
      WorkerReport report;
      world.recv(status->source(), kFromWorker, report);
      if (report.has_outcome) {
        master.finish(running.at(status->source()), report.outcome);
        running.erase(status->source());
      }
      if (master.has_work(waiting.size() + 1)) {
        assign(status->source());
      } else if (master.adaptive() && !master.exhausted()) {
        waiting.push_back(status->source());  // more cases may follow the results still out
      } else {
        send_home(status->source());
      }
      idle_sleep = std::chrono::microseconds(50);
      last_message = Clock::now();
    } else if (Clock::now() - last_message > std::chrono::microseconds(300)) {
      // Nothing arrived for a while: sleep instead of spinning (up to 20 ms; in a real
      // sweep results are seconds apart). Within 0.3 ms of the last message keep probing:
      // the next one is likely on its way.
      std::this_thread::sleep_for(idle_sleep);
      idle_sleep = std::min(idle_sleep * 2, std::chrono::microseconds(20000));
    }
    while (!waiting.empty() && master.has_work(waiting.size())) {
      assign(waiting.front());
      waiting.pop_front();
    }
    if (!waiting.empty() && master.exhausted()) {
      for (const int rank : waiting) send_home(rank);
      waiting.clear();
    }
    master.tick();
  }
  return master.close();
}

// Waits for a message without spinning: a blocking receive in Open MPI busy-polls, and
// idle ranks spinning on an oversubscribed node take the cores the others need.
// The reply of the master usually comes within microseconds: probe without sleeping for
// a short while, then sleep between probes (sleeps on a VM last a millisecond or more).
void wait_for_message(const boost::mpi::communicator& world, int source, int tag) {
  const auto spin_until = Clock::now() + std::chrono::microseconds(2000);
  auto pause = std::chrono::microseconds(50);
  while (!world.iprobe(source, tag)) {
    if (Clock::now() < spin_until) continue;
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(5000));
  }
}

void run_worker(const boost::mpi::communicator& world, const CaseExecutor& execute) {
  WorkerReport report;  // the first report only says "ready"
  while (true) {
    world.send(0, kFromWorker, report);
    Assignment task;
    wait_for_message(world, 0, kToWorker);
    world.recv(0, kToWorker, task);
    if (task.stop) return;
    report.has_outcome = true;
    report.outcome = execute(task.index, task.case_id, task.parameters);
  }
}

}  // namespace

RunSummary run_sweep(const boost::mpi::communicator& world, const config::SweepSpec& spec, const RunOptions& options) {
  install_interrupt_handlers();
  // The master opens the archive first; if that fails (it exists, the config differs)
  // the workers are told to go home instead of waiting for work forever.
  std::unique_ptr<Master> master;
  std::exception_ptr failure;
  if (world.rank() == 0) {
    try {
      master = std::make_unique<Master>(spec, options, std::max(1, world.size() - 1));
    } catch (...) {
      failure = std::current_exception();
    }
  }
  bool ready = !failure;
  boost::mpi::broadcast(world, ready, 0);
  if (failure) std::rethrow_exception(failure);
  if (!ready) return {};
  if (world.rank() == 0) return run_master(world, *master);
  run_worker(world, options.execute);
  return {};
}

}  // namespace cofsweep::ensemble
