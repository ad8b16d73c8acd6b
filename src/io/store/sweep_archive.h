// The archive of a running sweep, safe against being killed at any moment.
//
// HDF5 updates a file in place, so a process killed in the middle of a write can leave
// it unreadable. Here the archive file is never written in place: a result goes first
// to an append-only journal beside it (ARCHIVE.journal; a record is length + CRC +
// payload, so a torn last record is recognised and ignored), and a commit writes the
// journal's results into a spare copy of the archive (ARCHIVE.spare), flushes it and
// renames it over the archive; the old file becomes the spare and gets the byte ranges
// the commit wrote (tracked_file.h), so that it is the archive's copy again.
// The archive on disk is therefore always a complete HDF5 file whose `done` cases are
// whole; what the journal holds beyond it is applied by the next commit, by `--resume`,
// and shown by `summary`. A run that ends normally leaves neither journal nor spare.
// One run writes an archive at a time: ARCHIVE.lock is flock()ed while it does.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "shear/protocol.h"
#include "store/archive.h"

namespace cofsweep::store {

class SweepArchive {
 public:
  // A new sweep: the archive with every row pending, written atomically. An existing
  // file is an error unless `overwrite` (and its journal is then discarded).
  static SweepArchive create(const std::string& path, const std::string& config_text, const ArchiveLayout& layout,
                             const std::vector<CaseRow>& rows, bool overwrite, double commit_interval_s);
  // Continues a sweep: the archive must have been written from the same config; a
  // journal left by a killed run is applied first. Where the archive itself was never
  // written (a disk that filled before it was complete) but a journal holds results,
  // `fresh` (the layout and rows create() would have been given) makes it anew and the
  // journal is applied to it: each record must be the case the fresh row of its index
  // describes (same id and parameters), else the journal is another sweep's.
  struct FreshArchive {
    ArchiveLayout layout;
    std::vector<CaseRow> rows;
  };
  static SweepArchive resume(const std::string& path, const std::string& config_text, double commit_interval_s,
                             const FreshArchive* fresh = nullptr);

  SweepArchive(SweepArchive&&) noexcept;
  SweepArchive& operator=(SweepArchive&&) noexcept;
  ~SweepArchive();  // commits what is pending

  [[nodiscard]] const std::vector<CaseRow>& rows() const;
  [[nodiscard]] const ArchiveLayout& layout() const;
  [[nodiscard]] const std::string& path() const;

  // Rows for cases an adaptive run adds (a fit's proposals), pending, after the others;
  // in the archive from the next commit on. Returns the index of the first.
  std::size_t add_rows(const std::vector<CaseRow>& rows);

  // Status changes that need no journal (they are redone after a crash anyway).
  void mark_running(std::size_t index);
  void mark_pending(std::size_t index);
  // Results: journaled at once, in the archive from the next commit on.
  void record_done(std::size_t index, const CaseRow& row, const shear::CaseParameters& p, const shear::CaseResult& r);
  void record_failed(std::size_t index, const CaseRow& row);

  // Called in every commit that writes cases (with its number, 1, 2, ...), after the
  // writes into the spare and before HDF5 has flushed and closed it: the kill tests end
  // the process there, leaving a torn spare.
  void set_commit_observer(std::function<void(std::size_t commit)> observer);

  [[nodiscard]] bool commit_due() const;
  void commit();
  [[nodiscard]] std::size_t journaled_since_commit() const;

 private:
  struct State;
  explicit SweepArchive(std::unique_ptr<State> s);
  std::unique_ptr<State> state_;
};

// Results in the journal of a killed run that the archive (whose rows are given) does
// not have yet.
std::size_t count_journal_records(const std::string& archive_path, const std::vector<CaseRow>& rows);

}  // namespace cofsweep::store
