#include "io/sweep_archive.h"

#include <boost/archive/binary_iarchive.hpp>
#include <boost/archive/binary_oarchive.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/input_error.h"
#include "io/serialization.h"

namespace cofsweep::io {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr std::uint32_t kRecordMagic = 0x314a5343;  // "CSJ1"

std::uint32_t crc32(const std::string& data) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xffffffffu;
  for (unsigned char byte : data) c = table[(c ^ byte) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

// One journal record: a finished case (done with its series, or failed).
struct JournalRecord {
  std::uint64_t index = 0;
  CaseRow row;
  bool has_result = false;
  dem::CaseParameters parameters;
  dem::CaseResult result;

  template <class Archive>
  void serialize(Archive& ar, unsigned /*version*/) {
    ar & index & row & has_result;
    if (has_result) ar & parameters & result;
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

}  // namespace

struct SweepArchive::State {
  std::string path;
  ArchiveLayout layout;
  std::vector<CaseRow> rows;
  std::vector<char> dirty;  // rows changed since the last commit
  double commit_interval_s = 10;
  Clock::time_point last_commit = Clock::now();
  std::size_t journaled = 0;
  int journal_fd = -1;

  void open_journal() {
    journal_fd = ::open(journal_path(path).c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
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
      if (w < 0) throw std::runtime_error("cannot write the journal " + journal_path(path));
      written += static_cast<std::size_t>(w);
    }
    ++journaled;
  }

  // Journal + status changes into a copy of the archive, then rename it over the archive.
  void commit() {
    const bool any_dirty = std::find(dirty.begin(), dirty.end(), 1) != dirty.end();
    if (journaled == 0 && !any_dirty) return;
    const std::string tmp = path + ".commit";
    fs::copy_file(path, tmp, fs::copy_options::overwrite_existing);
    {
      ArchiveWriter writer = ArchiveWriter::open(tmp);
      read_journal(journal_path(path), [&](const JournalRecord& r) {
        if (r.has_result) writer.write_case(r.index, r.row, r.parameters, r.result);
        else writer.write_row(r.index, r.row);
      });
      for (std::size_t k = 0; k < rows.size(); ++k) {
        if (dirty[k]) writer.write_row(k, rows[k]);
      }
      writer.close();
    }
    fsync_path(tmp);
    fs::rename(tmp, path);
    fsync_path(fs::absolute(path).parent_path().string(), true);
    if (::ftruncate(journal_fd, 0) != 0) throw std::runtime_error("cannot truncate the journal");
    std::fill(dirty.begin(), dirty.end(), 0);
    journaled = 0;
    last_commit = Clock::now();
  }
};

SweepArchive::SweepArchive(std::unique_ptr<State> s) : state_(std::move(s)) {}
SweepArchive::SweepArchive(SweepArchive&&) noexcept = default;
SweepArchive& SweepArchive::operator=(SweepArchive&&) noexcept = default;

SweepArchive::~SweepArchive() {
  if (!state_) return;
  try {
    state_->commit();
  } catch (...) {  // the journal keeps the results; --resume applies them
  }
  if (state_->journal_fd >= 0) ::close(state_->journal_fd);
  std::error_code ec;
  if (fs::exists(journal_path(state_->path), ec) && fs::file_size(journal_path(state_->path), ec) == 0) {
    fs::remove(journal_path(state_->path), ec);
  }
}

SweepArchive SweepArchive::create(const std::string& path, const std::string& config_text, const ArchiveLayout& layout,
                                  const std::vector<CaseRow>& rows, bool overwrite, double commit_interval_s) {
  if (fs::exists(path) && !overwrite) {
    throw InputError(path, 0, "the archive exists already; use --resume to continue it or --force to replace it");
  }
  const std::string tmp = path + ".commit";
  {
    ArchiveWriter writer = ArchiveWriter::create(tmp, config_text, layout, rows, true);
    writer.close();
  }
  fsync_path(tmp);
  fs::rename(tmp, path);
  std::error_code ec;
  fs::remove(journal_path(path), ec);
  auto s = std::make_unique<State>();
  s->path = path;
  s->layout = layout;
  s->rows = rows;
  s->dirty.assign(rows.size(), 0);
  s->commit_interval_s = commit_interval_s;
  s->open_journal();
  return SweepArchive(std::move(s));
}

SweepArchive SweepArchive::resume(const std::string& path, const std::string& config_text, double commit_interval_s) {
  if (!fs::exists(path)) throw InputError(path, 0, "no archive to resume (run without --resume to start the sweep)");
  auto s = std::make_unique<State>();
  {
    const ArchiveReader reader(path);
    if (reader.config_text() != config_text) {
      // Name the first line that differs: that is what the user changed.
      std::istringstream a(reader.config_text()), b(config_text);
      std::string la, lb;
      int line = 0;
      while (true) {
        const bool ga = static_cast<bool>(std::getline(a, la)), gb = static_cast<bool>(std::getline(b, lb));
        ++line;
        if (!ga && !gb) break;
        if (!ga || !gb || la != lb) break;
      }
      throw InputError(path, 0,
                       "the archive was written by a different sweep config (resolved line " + std::to_string(line) +
                           ": archive has '" + la + "', now '" + lb +
                           "'); resume with the same config and --set values, or use --force to start over");
    }
    s->layout = reader.layout();
    s->rows = reader.rows();
  }
  s->path = path;
  s->dirty.assign(s->rows.size(), 0);
  s->commit_interval_s = commit_interval_s;
  s->open_journal();
  // A killed run's journal: count it as pending work of this commit.
  s->journaled = read_journal(journal_path(path), [&](const JournalRecord& r) {
    if (r.index < s->rows.size()) s->rows[r.index] = r.row;
  });
  s->commit();
  return SweepArchive(std::move(s));
}

const std::vector<CaseRow>& SweepArchive::rows() const { return state_->rows; }
const ArchiveLayout& SweepArchive::layout() const { return state_->layout; }
const std::string& SweepArchive::path() const { return state_->path; }
std::size_t SweepArchive::journaled_since_commit() const { return state_->journaled; }

void SweepArchive::mark_running(std::size_t index) {
  state_->rows[index].status = CaseStatus::Running;
  state_->dirty[index] = 1;
}

void SweepArchive::mark_pending(std::size_t index) {
  state_->rows[index].status = CaseStatus::Pending;
  state_->dirty[index] = 1;
}

void SweepArchive::record_done(std::size_t index, const CaseRow& row, const dem::CaseParameters& p,
                               const dem::CaseResult& r) {
  JournalRecord record;
  record.index = index;
  record.row = row;
  record.row.status = CaseStatus::Done;
  record.has_result = true;
  record.parameters = p;
  record.result = r;
  state_->append(record);
  state_->rows[index] = record.row;
  state_->dirty[index] = 0;  // the journal record carries the row
}

void SweepArchive::record_failed(std::size_t index, const CaseRow& row) {
  JournalRecord record;
  record.index = index;
  record.row = row;
  record.row.status = CaseStatus::Failed;
  state_->append(record);
  state_->rows[index] = record.row;
  state_->dirty[index] = 0;
}

bool SweepArchive::commit_due() const {
  const double since = std::chrono::duration<double>(Clock::now() - state_->last_commit).count();
  return since >= state_->commit_interval_s;
}

void SweepArchive::commit() { state_->commit(); }

std::size_t count_journal_records(const std::string& archive_path) {
  if (!fs::exists(journal_path(archive_path))) return 0;
  return read_journal(journal_path(archive_path), [](const JournalRecord&) {});
}

}  // namespace cofsweep::io
