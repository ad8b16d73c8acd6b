#include "store/tracked_file.h"

#include <H5FDpublic.h>
#if H5_VERSION_GE(1, 13, 2)
#include <H5FDdevelop.h>  // the driver struct moved here, with a version field
#endif
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>

namespace cofsweep::store {

namespace {

struct DriverInfo {
  WriteLog* log;
};

struct TrackedFile {
  H5FD_t pub;  // first: HDF5 sees a TrackedFile* as an H5FD_t*
  int fd;
  haddr_t eoa;
  haddr_t eof;
  dev_t device;
  ino_t inode;
  WriteLog* log;
};

TrackedFile* tracked(H5FD_t* f) { return reinterpret_cast<TrackedFile*>(f); }
const TrackedFile* tracked(const H5FD_t* f) { return reinterpret_cast<const TrackedFile*>(f); }

void* info_copy(const void* info) {
  void* copy = std::malloc(sizeof(DriverInfo));
  if (copy) std::memcpy(copy, info, sizeof(DriverInfo));
  return copy;
}

herr_t info_free(void* info) {
  std::free(info);
  return 0;
}

void* info_get(H5FD_t* file) {
  const DriverInfo info{tracked(file)->log};
  return info_copy(&info);
}

H5FD_t* open_file(const char* name, unsigned flags, hid_t fapl, haddr_t /*maxaddr*/) {
  int o_flags = (flags & H5F_ACC_RDWR) ? O_RDWR : O_RDONLY;
  if (flags & H5F_ACC_TRUNC) o_flags |= O_TRUNC;
  if (flags & H5F_ACC_CREAT) o_flags |= O_CREAT;
  if (flags & H5F_ACC_EXCL) o_flags |= O_EXCL;
  const auto* info = static_cast<const DriverInfo*>(H5Pget_driver_info(fapl));
  const int fd = ::open(name, o_flags | O_CLOEXEC, 0666);
  if (fd < 0) return nullptr;
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return nullptr;
  }
  auto* f = static_cast<TrackedFile*>(std::calloc(1, sizeof(TrackedFile)));
  if (!f) {
    ::close(fd);
    return nullptr;
  }
  f->fd = fd;
  f->eof = static_cast<haddr_t>(st.st_size);
  f->device = st.st_dev;
  f->inode = st.st_ino;
  f->log = info ? info->log : nullptr;
  if (f->log) *f->log = WriteLog{};
  return &f->pub;
}

// Records the first failure of a write, truncation or close (see tracked_file.h);
// false without a log, where HDF5 is to see the failure itself.
bool record_failure(TrackedFile* f) {
  if (!f->log) return false;
  if (f->log->error == 0) f->log->error = errno != 0 ? errno : EIO;
  return true;
}

bool failed_before(const TrackedFile* f) { return f->log && f->log->error != 0; }

herr_t close_file(H5FD_t* file) {
  TrackedFile* f = tracked(file);
  struct stat st {};
  const bool sized = ::fstat(f->fd, &st) == 0;
  const bool ok = sized && ::close(f->fd) == 0;
  if (!sized) ::close(f->fd);
  const bool recorded = !ok && record_failure(f);
  if (f->log) {
    f->log->final_size = sized ? static_cast<std::uint64_t>(st.st_size) : 0;
    f->log->closed = true;
  }
  std::free(f);
  return ok || recorded ? 0 : -1;
}

int compare(const H5FD_t* a, const H5FD_t* b) {
  const TrackedFile* x = tracked(a);
  const TrackedFile* y = tracked(b);
  if (x->device != y->device) return x->device < y->device ? -1 : 1;
  if (x->inode != y->inode) return x->inode < y->inode ? -1 : 1;
  return 0;
}

herr_t query(const H5FD_t* /*file*/, unsigned long* flags) {
  // As sec2: metadata aggregated and accumulated, raw data sieved, small raw data
  // aggregated (this decides the file's layout and the number of writes).
  if (flags) {
    *flags = H5FD_FEAT_AGGREGATE_METADATA | H5FD_FEAT_ACCUMULATE_METADATA | H5FD_FEAT_DATA_SIEVE |
             H5FD_FEAT_AGGREGATE_SMALLDATA | H5FD_FEAT_POSIX_COMPAT_HANDLE;
  }
  return 0;
}

haddr_t get_eoa(const H5FD_t* file, H5FD_mem_t /*type*/) { return tracked(file)->eoa; }
herr_t set_eoa(H5FD_t* file, H5FD_mem_t /*type*/, haddr_t addr) {
  tracked(file)->eoa = addr;
  return 0;
}
haddr_t get_eof(const H5FD_t* file, H5FD_mem_t /*type*/) { return tracked(file)->eof; }

herr_t get_handle(H5FD_t* file, hid_t /*fapl*/, void** handle) {
  if (!handle) return -1;
  *handle = &tracked(file)->fd;
  return 0;
}

herr_t read_bytes(H5FD_t* file, H5FD_mem_t /*type*/, hid_t /*dxpl*/, haddr_t addr, size_t size, void* buffer) {
  TrackedFile* f = tracked(file);
  if (addr == HADDR_UNDEF || addr + size < addr || addr + size > f->eoa) return -1;
  auto* out = static_cast<unsigned char*>(buffer);
  while (size > 0) {
    const ssize_t n = ::pread(f->fd, out, size, static_cast<off_t>(addr));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return -1;
    if (n == 0) {  // past the end of the file: zeros, as sec2
      std::memset(out, 0, size);
      break;
    }
    out += n;
    addr += static_cast<haddr_t>(n);
    size -= static_cast<size_t>(n);
  }
  return 0;
}

herr_t write_bytes(H5FD_t* file, H5FD_mem_t /*type*/, hid_t /*dxpl*/, haddr_t addr, size_t size, const void* buffer) {
  TrackedFile* f = tracked(file);
  if (addr == HADDR_UNDEF || addr + size < addr || addr + size > f->eoa) return -1;
  if (failed_before(f)) return 0;  // the file is lost: let HDF5 finish and close it
  if (f->log) {
    try {
      f->log->ranges.emplace_back(addr, size);
    } catch (const std::bad_alloc&) {
      return -1;
    }
  }
  const auto* in = static_cast<const unsigned char*>(buffer);
  haddr_t at = addr;
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::pwrite(f->fd, in, left, static_cast<off_t>(at));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;
      return record_failure(f) ? 0 : -1;
    }
    in += n;
    at += static_cast<haddr_t>(n);
    left -= static_cast<size_t>(n);
  }
  f->eof = std::max(f->eof, addr + size);
  return 0;
}

herr_t flush(H5FD_t* /*file*/, hid_t /*dxpl*/, hbool_t /*closing*/) { return 0; }  // as sec2: no fsync

herr_t truncate_file(H5FD_t* file, hid_t /*dxpl*/, hbool_t /*closing*/) {
  TrackedFile* f = tracked(file);
  if (failed_before(f)) return 0;
  if (f->eoa != f->eof) {
    if (::ftruncate(f->fd, static_cast<off_t>(f->eoa)) != 0) return record_failure(f) ? 0 : -1;
    f->eof = f->eoa;
  }
  return 0;
}

herr_t lock(H5FD_t* file, hbool_t rw) {
  return ::flock(tracked(file)->fd, (rw ? LOCK_EX : LOCK_SH) | LOCK_NB) == 0 ? 0 : -1;
}
herr_t unlock(H5FD_t* file) { return ::flock(tracked(file)->fd, LOCK_UN) == 0 ? 0 : -1; }

H5FD_class_t make_class() {
  H5FD_class_t c{};
#if H5_VERSION_GE(1, 13, 2)
  c.version = H5FD_CLASS_VERSION;
  c.value = static_cast<H5FD_class_value_t>(333);  // 256..511: for drivers not registered with The HDF Group
#endif
  c.name = "cofsweep_tracked";
  c.maxaddr = static_cast<haddr_t>((std::uint64_t{1} << 63) - 1);
  c.fc_degree = H5F_CLOSE_WEAK;
  c.fapl_size = sizeof(DriverInfo);
  c.fapl_get = info_get;
  c.fapl_copy = info_copy;
  c.fapl_free = info_free;
  c.open = open_file;
  c.close = close_file;
  c.cmp = compare;
  c.query = query;
  c.get_eoa = get_eoa;
  c.set_eoa = set_eoa;
  c.get_eof = get_eof;
  c.get_handle = get_handle;
  c.read = read_bytes;
  c.write = write_bytes;
  c.flush = flush;
  c.truncate = truncate_file;
  c.lock = lock;
  c.unlock = unlock;
  const H5FD_mem_t map[] = H5FD_FLMAP_DICHOTOMY;
  std::copy(std::begin(map), std::end(map), c.fl_map);
  return c;
}

hid_t driver_id() {
  static const H5FD_class_t cls = make_class();
  static hid_t id = -1;
  if (id < 0 || H5Iis_valid(id) <= 0) id = H5FDregister(&cls);  // again after an H5close
  if (id < 0) throw std::runtime_error("HDF5: cannot register the tracking file driver");
  return id;
}

struct Fd {
  int fd;
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

void tracked_file_access(hid_t fapl, WriteLog* log) {
  const DriverInfo info{log};
  if (H5Pset_driver(fapl, driver_id(), &info) < 0)
    throw std::runtime_error("HDF5: cannot set the tracking file driver");
}

bool copy_written_ranges(const std::string& source, const std::string& target, const WriteLog& log) {
  const Fd in(::open(source.c_str(), O_RDONLY | O_CLOEXEC));
  if (in.fd < 0) throw std::runtime_error("cannot open " + source);
  const Fd out(::open(target.c_str(), O_RDWR | O_CLOEXEC));
  if (out.fd < 0) return false;
  // Whoever holds the file (an HDF5 reader of the archive of a commit ago) keeps it as
  // it is; HDF5's own writer would refuse it the same way.
  if (::flock(out.fd, LOCK_EX | LOCK_NB) != 0) return false;
  auto ranges = log.ranges;
  std::sort(ranges.begin(), ranges.end());
  std::vector<char> buffer;
  std::uint64_t done_to = 0;  // ranges overlap (a block rewritten): copy each byte once
  for (auto [addr, size] : ranges) {
    std::uint64_t begin = std::max(addr, done_to);
    const std::uint64_t end = std::min<std::uint64_t>(addr + size, log.final_size);
    while (begin < end) {
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(end - begin, 1u << 20));
      buffer.resize(n);
      const ssize_t r = ::pread(in.fd, buffer.data(), n, static_cast<off_t>(begin));
      if (r <= 0) throw std::runtime_error("cannot read " + source);
      std::size_t written = 0;
      while (written < static_cast<std::size_t>(r)) {
        const ssize_t w = ::pwrite(out.fd, buffer.data() + written, static_cast<std::size_t>(r) - written,
                                   static_cast<off_t>(begin + written));
        if (w <= 0) throw std::runtime_error("cannot write " + target);
        written += static_cast<std::size_t>(w);
      }
      begin += static_cast<std::uint64_t>(r);
    }
    done_to = std::max(done_to, end);
  }
  if (::ftruncate(out.fd, static_cast<off_t>(log.final_size)) != 0) throw std::runtime_error("cannot size " + target);
  return true;
}

}  // namespace cofsweep::store
