// An HDF5 file driver for POSIX files that records which byte ranges it writes, so
// that a second file holding the same bytes before can be brought to the same bytes
// after by copying only those ranges (the spare of a sweep archive, see
// sweep_archive.cpp), instead of repeating every HDF5 operation on it.
//
//   WriteLog log;
//   hid_t fapl = ...;  tracked_file_access(fapl, &log);
//   H5Fopen(a, H5F_ACC_RDWR, fapl) ... H5Fclose  // log.closed, log.ranges, log.final_size
//   copy_written_ranges(a, b, log);               // b: the bytes a had before -> a's bytes now
//
// Reads, writes, truncation and locking behave as in HDF5's own sec2 driver (pread,
// pwrite, ftruncate at close, flock), with the same features, so files are laid out
// the same way and readable by any HDF5 program: no driver information is stored.
//
// A write that fails (disk full, file too large) is recorded in the log, and from then
// on writes are skipped: HDF5 1.10 cannot close a file whose writes fail (its close
// fails, and it crashes on that file when the program exits), so the driver lets it
// close the file, and the owner of the log reports the error and discards the file.
//
// Written against the driver struct of HDF5 1.10 (Debian 12); HDF5 1.13.2 and later
// (1.14: Debian 13) version the struct, and the version fields are set for them.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace cofsweep::store {

struct WriteLog {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;  // (address, size) of every write
  std::uint64_t final_size = 0;                                 // the file's size when the driver closed it
  bool closed = false;  // the driver closed the file (all writes are in `ranges`)
  int error = 0;        // errno of the first failed write, truncation or close: the file is not usable
};

// Makes the file access property list use the tracking driver, writes going to `log`
// (which must outlive the file).
void tracked_file_access(hid_t fapl, WriteLog* log);

// Copies the ranges of `log` from `source` to `target` and gives `target` the size of
// `source`. Returns false, leaving `target` as it is, if `target` is locked by another
// process (an HDF5 reader still holding it) or cannot be opened; throws on I/O errors.
bool copy_written_ranges(const std::string& source, const std::string& target, const WriteLog& log);

}  // namespace cofsweep::store
