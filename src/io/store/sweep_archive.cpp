#include "store/sweep_archive.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <boost/archive/binary_iarchive.hpp>
#include <boost/archive/binary_oarchive.hpp>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <set>
#include <sstream>
#include <thread>
#include <utility>

#include "common/input_error.h"
#include "config/sweep_config.h"
#include "store/output_path.h"
#include "store/serialization.h"
#include "store/tracked_file.h"

namespace cofsweep::store {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr std::uint32_t kRecordMagic = 0x314a5343;  // "CSJ1"

// CRC-32 (IEEE, as in zip and PNG) of a record's payload: zlib's, several times faster
// than a byte-wise table on the 36 KB of a typical result.
std::uint32_t crc32(const std::string& data) {
  uLong c = ::crc32(0L, Z_NULL, 0);
  const auto* bytes = reinterpret_cast<const Bytef*>(data.data());
  std::size_t left = data.size();
  while (left > 0) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(left, 1u << 30));
    c = ::crc32(c, bytes, n);
    bytes += n;
    left -= n;
  }
  return static_cast<std::uint32_t>(c);
}

// One journal record: a finished case (done with its series, or failed).
struct JournalRecord {
  std::uint64_t index = 0;
  CaseRow row;
  bool has_result = false;
  shear::CaseParameters parameters;
  shear::CaseResult result;

  template <class Archive>
  void serialize(Archive& ar, unsigned /*version*/) {
    ar& index& row& has_result;
    if (has_result) ar& parameters& result;
  }
};

std::string journal_path(const std::string& archive) { return archive + ".journal"; }

void fsync_path(const std::string& path, bool directory = false) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// Reads the complete records of a journal; a torn or damaged tail ends the list.
template <class F>
std::size_t read_journal(const std::string& path, F&& apply) {
  std::ifstream in(path, std::ios::binary);
  std::size_t n = 0;
  while (in) {
    std::uint32_t magic = 0, crc = 0;
    std::uint64_t size = 0;
    if (!in.read(reinterpret_cast<char*>(&magic), sizeof magic) || magic != kRecordMagic) break;
    if (!in.read(reinterpret_cast<char*>(&size), sizeof size) || size > (1ull << 34)) break;
    if (!in.read(reinterpret_cast<char*>(&crc), sizeof crc)) break;
    std::string payload(size, '\0');
    if (!in.read(payload.data(), static_cast<std::streamsize>(size)) || crc32(payload) != crc) break;
    std::istringstream stream(payload);
    JournalRecord record;
    boost::archive::binary_iarchive ia(stream, boost::archive::no_header);
    ia >> record;
    apply(record);
    ++n;
  }
  return n;
}

// The host name, for the lock file: a pid means something only on its own host (the
// archive may be on a shared file system).
std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "?";
  return name;
}

// Who holds a lock, from what it wrote into the lock file: "PID HOST PARENT_PID".
struct LockHolder {
  long pid = 0;
  std::string host;
  long parent = 0;  // its parent when it took the lock: mpirun, or the shell
  std::string text;

  static LockHolder of(int fd) {
    LockHolder h;
    std::string content(128, '\0');
    const ssize_t n = ::pread(fd, content.data(), content.size(), 0);
    content.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    std::istringstream in(content);
    in >> h.pid >> h.host >> h.parent;
    h.text = h.pid > 0 ? std::to_string(h.pid) + (h.host.empty() ? "" : " on " + h.host) : "?";
    return h;
  }

  // A holder on this host that is ending: gone already, a zombie, or orphaned (its
  // parent, mpirun, was killed: it gets SIGTERM from end_with_launcher, or Open MPI
  // ends it seconds later).
  [[nodiscard]] bool going_away() const {
    if (pid <= 0 || host != host_name()) return false;
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string line;
    if (!std::getline(stat, line)) return true;
    const auto close = line.rfind(')');  // the command name may contain spaces
    if (close == std::string::npos) return false;
    std::istringstream rest(line.substr(close + 1));
    char state = 0;
    long ppid = 0;
    rest >> state >> ppid;
    return state == 'Z' || state == 'X' || (parent > 0 && ppid != parent);
  }
};

// One writer per archive: ARCHIVE.lock, flock()ed for the whole run. Two masters on one
// archive (a --resume started while the ranks of a killed mpirun still end) would swap
// files under each other. The kernel drops the lock when its holder dies, even by
// SIGKILL, so a stale file never blocks a resume; a holder that is ending is waited for.
class WriterLock {
 public:
  static constexpr auto kWaitForEndingHolder = std::chrono::seconds(10);

  WriterLock() = default;
  explicit WriterLock(const std::string& archive) : path_(archive + ".lock") {
    bool announced = false;
    const auto give_up = Clock::now() + kWaitForEndingHolder;
    for (int attempt = 0; attempt < 10;) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0) throw InputError(archive, 0, "cannot create the lock file " + path_ + ": " + std::strerror(errno));
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const LockHolder holder = LockHolder::of(fd_);
        ::close(fd_);
        fd_ = -1;
        if (holder.going_away() && Clock::now() < give_up) {
          if (!announced) {
            std::cerr << "cofsweep: " << archive << ": waiting for pid " << holder.text
                      << ", the run of an ended mpirun, to let go of it (up to " << kWaitForEndingHolder.count()
                      << " s)\n";
            announced = true;
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
          continue;
        }
        throw InputError(
            archive, 0,
            "another cofsweep run is writing this archive (pid " + holder.text + ", " + path_ + ")" +
                (holder.going_away() ? " and did not end within " + std::to_string(kWaitForEndingHolder.count()) + " s"
                                     : "") +
                "; wait until it has ended and try again");
      }
      // The holder before us may have unlinked the file after we opened it: the lock
      // counts only on the file that the name still names.
      struct stat held {
      }, named{};
      if (::fstat(fd_, &held) == 0 && ::stat(path_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
          held.st_dev == named.st_dev) {
        const std::string owner =
            std::to_string(::getpid()) + " " + host_name() + " " + std::to_string(::getppid()) + "\n";
        if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, owner.data(), owner.size(), 0) < 0) {
          // the owner is only a hint for the messages above
        }
        return;
      }
      ::close(fd_);
      fd_ = -1;
      ++attempt;
    }
    throw InputError(archive, 0, "cannot lock " + path_ + " (it keeps being replaced)");
  }
  WriterLock(WriterLock&& o) noexcept : path_(std::move(o.path_)), fd_(std::exchange(o.fd_, -1)) {}
  WriterLock& operator=(WriterLock&& o) noexcept {
    if (this != &o) {
      release();
      path_ = std::move(o.path_);
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;
  ~WriterLock() { release(); }
  // Unlinked while still held, so that nobody takes the lock on a file about to vanish.
  void release() {
    if (fd_ < 0) return;
    ::unlink(path_.c_str());
    ::close(fd_);
    fd_ = -1;
  }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace

std::string spare_path(const std::string& archive) { return archive + ".spare"; }

// The archive has a spare: after every commit a byte-for-byte copy of it. The journal
// holds the results since the last commit, so
//   archive + journal = everything.
// A commit applies the journal to the spare, which then becomes the archive (an atomic
// rename; the old archive becomes the spare). The new spare then lacks exactly the
// bytes this commit wrote, which the tracking file driver recorded: copying those
// ranges over makes it the archive's copy again, and the journal is emptied. Every
// case goes through HDF5 once; no commit copies the whole file (only --resume does,
// once, and a commit whose spare a reader still holds).
struct SweepArchive::State {
  std::string path;
  ArchiveLayout layout;
  std::vector<CaseRow> rows;
  std::set<std::size_t> changed_rows;  // since the last commit
  double commit_interval_s = 10;
  Clock::time_point last_commit = Clock::now();
  std::size_t journaled = 0;  // records since the last commit
  int journal_fd = -1;
  std::size_t case_commits = 0;                     // commits that wrote a case
  std::function<void(std::size_t)> commit_written;  // see set_commit_observer
  WriterLock lock;

  void open_journal() {
    journal_fd = ::open(journal_path(path).c_str(), O_RDWR | O_CREAT | O_APPEND, 0644);
    if (journal_fd < 0) throw std::runtime_error("cannot open the journal " + journal_path(path));
  }

  void append(const JournalRecord& record) {
    std::ostringstream stream;
    {
      boost::archive::binary_oarchive oa(stream, boost::archive::no_header);
      oa << record;
    }
    const std::string payload = stream.str();
    const std::uint64_t size = payload.size();
    const std::uint32_t crc = crc32(payload);
    std::string bytes(sizeof kRecordMagic + sizeof size + sizeof crc, '\0');
    std::memcpy(bytes.data(), &kRecordMagic, sizeof kRecordMagic);
    std::memcpy(bytes.data() + 4, &size, sizeof size);
    std::memcpy(bytes.data() + 12, &crc, sizeof crc);
    bytes += payload;
    // One write() of the whole record: a kill leaves it whole or torn, never mixed.
    std::size_t written = 0;
    while (written < bytes.size()) {
      const ssize_t w = ::write(journal_fd, bytes.data() + written, bytes.size() - written);
      if (w < 0) {
        const std::string reason = std::strerror(errno);
        const std::string note = free_space_note(path);
        throw std::runtime_error("cannot write the journal " + journal_path(path) + " (" + reason +
                                 (note.empty() ? "" : "; " + note) +
                                 "): this result is lost, those before it are in the archive and the journal; "
                                 "free space and continue with --resume");
      }
      written += static_cast<std::size_t>(w);
    }
    ++journaled;
  }

  // A commit that fails (a full disk) keeps the journal: --resume applies it.
  void commit() {
    if (journaled == 0 && changed_rows.empty()) return;
    try {
      commit_journal();
    } catch (const std::exception& e) {
      const std::string note = free_space_note(path);
      throw std::runtime_error(
          "cannot commit to " + path + " (" + e.what() + (note.empty() ? "" : "; " + note) + "): the " +
          std::to_string(journaled) +
          (journaled == 1 ? " result since the last commit is" : " results since the last commit are") + " kept in " +
          journal_path(path) + "; free space and continue with --resume");
    }
  }

  void commit_journal() {
    const std::string spare = spare_path(path);
    WriteLog written;
    try {
      ArchiveWriter writer = open_spare(&written);
      writer.set_flush_each_write(false);  // the rename below is what makes it count
      bool wrote_case = false;
      read_journal(journal_path(path), [&](const JournalRecord& r) {
        if (r.has_result) writer.write_case(r.index, r.row, r.parameters, r.result, ArchiveWriter::RowWrite::Later);
        wrote_case = wrote_case || r.has_result;
      });
      writer.write_rows(rows, {changed_rows.begin(), changed_rows.end()});
      if (wrote_case) {
        ++case_commits;
        if (commit_written) commit_written(case_commits);
      }
      writer.close();
    } catch (...) {
      // A spare that a commit failed to write (disk full) is no copy of anything: the
      // next commit, or --resume, starts again from the archive.
      std::error_code ignored;
      fs::remove(spare, ignored);
      throw;
    }
    fsync_path(spare);
    // Swap: the spare becomes the archive, the archive the spare. The archive name
    // always names a complete file: the old one until the rename, the new one after.
    const std::string old = path + ".old";
    fs::remove(old);
    fs::create_hard_link(path, old);
    fs::rename(spare, path);
    fs::rename(old, spare);
    fsync_path(fs::absolute(path).parent_path().string(), true);
    // The archive has the journal now. The new spare (the archive as it was) gets what
    // this commit wrote; if a reader still holds it, it is left to them (unlinked) and
    // the next commit copies the archive instead. A kill in between leaves a spare that
    // --resume replaces anyway.
    if (!written.closed || !copy_written_ranges(path, spare, written)) fs::remove(spare);
    if (::ftruncate(journal_fd, 0) != 0) throw std::runtime_error("cannot empty the journal " + journal_path(path));
    changed_rows.clear();
    journaled = 0;
    last_commit = Clock::now();
  }

  // The spare for writing: the archive's copy. If someone still reads it (h5py holding
  // the archive of one commit ago: HDF5 locks the file), or a commit could not bring it
  // up to date, it is left to them: unlinked, and a new one copied from the archive.
  ArchiveWriter open_spare(WriteLog* log) {
    const std::string spare = spare_path(path);
    if (fs::exists(spare)) {
      try {
        return ArchiveWriter::open(spare, log);
      } catch (const std::runtime_error&) {
        fs::remove(spare);
      }
    }
    fs::copy_file(path, spare);
    return ArchiveWriter::open(spare, log);
  }

  // A clean end: the archive has everything, spare and journal go.
  void finish() {
    commit();
    if (journal_fd >= 0) ::close(journal_fd);
    journal_fd = -1;
    std::error_code ec;
    fs::remove(spare_path(path), ec);
    fs::remove(journal_path(path), ec);
    lock.release();
  }
};

SweepArchive::SweepArchive(std::unique_ptr<State> s) : state_(std::move(s)) {}
SweepArchive::SweepArchive(SweepArchive&&) noexcept = default;
SweepArchive& SweepArchive::operator=(SweepArchive&&) noexcept = default;

SweepArchive::~SweepArchive() {
  if (!state_) return;
  try {
    state_->finish();
  } catch (...) {  // the journal and the spare keep the results; --resume applies them
  }
}

// The archive with every row as given, under a temporary name and renamed (a reader
// never sees half a file), then its spare. A spare that does not fit on the disk is not
// fatal: the first commit copies it again (and says so if it cannot).
namespace {
void write_new_archive(const std::string& path, const std::string& config_text, const ArchiveLayout& layout,
                       const std::vector<CaseRow>& rows) {
  const std::string tmp = path + ".commit";
  try {
    ArchiveWriter writer = ArchiveWriter::create(tmp, config_text, layout, rows, true);
    writer.close();
    fsync_path(tmp);
    fs::rename(tmp, path);
  } catch (const std::exception& e) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    const std::string note = free_space_note(path);
    throw std::runtime_error("cannot create the archive " + path + " (" + e.what() + (note.empty() ? "" : "; " + note) +
                             "); nothing was run");
  }
  try {
    fs::copy_file(path, spare_path(path), fs::copy_options::overwrite_existing);
  } catch (const std::exception& e) {
    std::error_code ignored;
    fs::remove(spare_path(path), ignored);
    const std::string note = free_space_note(path);
    std::cerr << "cofsweep: " << path << ": no room for its spare copy yet (" << e.what()
              << (note.empty() ? "" : "; " + note) << "); the first commit tries again\n";
  }
}
// The complete records of the journal of an archive that was never written, each checked
// to be the case the fresh row of its number describes (same id, parameters and texts);
// InputError when one is another sweep's.
std::size_t journal_records_of_this_sweep(const std::string& path, const SweepArchive::FreshArchive& fresh) {
  const auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](double x, double y) {
             return x == y || (std::isnan(x) && std::isnan(y));
           });
  };
  return read_journal(journal_path(path), [&](const JournalRecord& r) {
    if (r.index >= fresh.rows.size()) return;  // a case an adaptive run added
    const CaseRow& expected = fresh.rows[r.index];
    if (r.row.case_id != expected.case_id || !same(r.row.parameters, expected.parameters) ||
        r.row.texts != expected.texts) {
      throw InputError(journal_path(path), 0,
                       "there is no archive, and this journal's case " + r.row.case_id +
                           " is not this sweep's case of that number: it was written by another sweep config; "
                           "resume with the same config, or run without --resume");
    }
  });
}
}  // namespace

SweepArchive SweepArchive::create(const std::string& path, const std::string& config_text, const ArchiveLayout& layout,
                                  const std::vector<CaseRow>& rows, bool overwrite, double commit_interval_s) {
  const auto refuse_existing = [&] {
    if (fs::exists(path) && !overwrite) {
      throw InputError(path, 0, "the archive exists already; use --resume to continue it or --force to replace it");
    }
  };
  refuse_existing();
  check_output_path(path);
  WriterLock lock(path);
  refuse_existing();  // again under the lock: another run may have written it meanwhile
  std::error_code ec;
  fs::remove(journal_path(path), ec);
  write_new_archive(path, config_text, layout, rows);
  auto s = std::make_unique<State>();
  s->path = path;
  s->layout = layout;
  s->rows = rows;
  s->commit_interval_s = commit_interval_s;
  s->lock = std::move(lock);
  s->open_journal();
  return SweepArchive(std::move(s));
}

SweepArchive SweepArchive::resume(const std::string& path, const std::string& config_text, double commit_interval_s,
                                  const FreshArchive* fresh) {
  const bool no_archive = !fs::exists(path) && !fs::exists(path + ".old");
  const bool journal_only = no_archive && fresh && journal_records_of_this_sweep(path, *fresh) > 0;
  if (no_archive && !journal_only) {
    throw InputError(path, 0, "no archive to resume (run without --resume to start the sweep)");
  }
  check_output_path(path);
  auto s = std::make_unique<State>();
  s->lock = WriterLock(path);
  // A kill between the renames of a commit can leave the spare under its .old name.
  std::error_code ec;
  if (!fs::exists(path) && fs::exists(path + ".old")) fs::rename(path + ".old", path, ec);
  if (!fs::exists(path) && journal_only) {
    std::cerr << "cofsweep: " << path << " was never written (the disk filled before it was complete); made anew "
              << "from the config, with the results of " << journal_path(path) << "\n";
    write_new_archive(path, config_text, fresh->layout, fresh->rows);
  }
  if (!fs::exists(path)) throw InputError(path, 0, "no archive to resume (run without --resume to start the sweep)");
  {
    const ArchiveReader reader(path);
    check_continuable(reader);
    if (const auto d = config::first_config_difference(reader.config_text(), config_text)) {
      throw InputError(path, 0,
                       "the archive was written by a different sweep config: " + d->key + " is " + d->first +
                           " in the archive, " + d->second +
                           " now; resume with the same config and --set values, or use --force to start over");
    }
    s->layout = reader.layout();
    s->rows = reader.rows();
  }
  // The spare may be behind by more than the journal after a kill in a commit: start it
  // again from the archive (which the whole journal may be applied to: writes repeat
  // harmlessly).
  fs::copy_file(path, spare_path(path), fs::copy_options::overwrite_existing);
  fs::remove(path + ".old", ec);
  s->path = path;
  s->commit_interval_s = commit_interval_s;
  s->open_journal();
  s->journaled = read_journal(journal_path(path), [&](const JournalRecord& r) {
    // A case an adaptive run (a fit) added after the last commit: its row is in the record.
    while (s->rows.size() < r.index) {
      CaseRow missing;
      missing.case_id = config::case_id(s->rows.size());
      missing.status = CaseStatus::Failed;
      missing.message = "lost with the run that added it";
      missing.parameters.assign(s->layout.parameter_columns.size(), std::numeric_limits<double>::quiet_NaN());
      missing.texts.assign(s->layout.parameter_columns.size(), std::string());
      s->changed_rows.insert(s->rows.size());
      s->rows.push_back(std::move(missing));
    }
    if (r.index == s->rows.size()) s->rows.push_back(r.row);
    s->rows[r.index] = r.row;
    s->changed_rows.insert(r.index);
  });
  s->commit();
  return SweepArchive(std::move(s));
}

const std::vector<CaseRow>& SweepArchive::rows() const { return state_->rows; }
const ArchiveLayout& SweepArchive::layout() const { return state_->layout; }
const std::string& SweepArchive::path() const { return state_->path; }
std::size_t SweepArchive::journaled_since_commit() const { return state_->journaled; }

std::size_t SweepArchive::add_rows(const std::vector<CaseRow>& rows) {
  const std::size_t first = state_->rows.size();
  for (const CaseRow& row : rows) {
    state_->changed_rows.insert(state_->rows.size());
    state_->rows.push_back(row);
  }
  return first;
}

void SweepArchive::mark_running(std::size_t index) {
  state_->rows[index].status = CaseStatus::Running;
  state_->changed_rows.insert(index);
}

void SweepArchive::mark_pending(std::size_t index) {
  state_->rows[index].status = CaseStatus::Pending;
  state_->changed_rows.insert(index);
}

void SweepArchive::record_done(std::size_t index, const CaseRow& row, const shear::CaseParameters& p,
                               const shear::CaseResult& r) {
  JournalRecord record;
  record.index = index;
  record.row = row;
  record.row.status = CaseStatus::Done;
  record.has_result = true;
  record.parameters = p;
  record.result = r;
  state_->append(record);
  state_->rows[index] = record.row;
  state_->changed_rows.insert(index);
}

void SweepArchive::record_failed(std::size_t index, const CaseRow& row) {
  JournalRecord record;
  record.index = index;
  record.row = row;
  record.row.status = CaseStatus::Failed;
  state_->append(record);
  state_->rows[index] = record.row;
  state_->changed_rows.insert(index);
}

void SweepArchive::set_commit_observer(std::function<void(std::size_t)> observer) {
  state_->commit_written = std::move(observer);
}

bool SweepArchive::commit_due() const {
  const double since = std::chrono::duration<double>(Clock::now() - state_->last_commit).count();
  return since >= state_->commit_interval_s;
}

void SweepArchive::commit() { state_->commit(); }

std::size_t count_journal_records(const std::string& archive_path, const std::vector<CaseRow>& rows) {
  if (!fs::exists(journal_path(archive_path))) return 0;
  std::size_t n = 0;
  read_journal(journal_path(archive_path), [&](const JournalRecord& r) {
    if (r.index >= rows.size() || rows[r.index].status != r.row.status) ++n;
  });
  return n;
}

}  // namespace cofsweep::store
