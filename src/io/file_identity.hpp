#pragma once
// What the writer needs to know of the output file beyond HDF5: whether another process holds
// it open for writing (HDF5's own lock, an flock), and whether the path still names the file
// the run writes (a removed folder or a replaced file would otherwise end in a "completed" run
// with no file).

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <string>

namespace chute {

struct FileIdentity {
  dev_t device = 0;
  ino_t inode = 0;
  bool exists = false;
  bool operator==(const FileIdentity&) const = default;
};

inline FileIdentity identity_of(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return {};
  return {st.st_dev, st.st_ino, true};
}

inline FileIdentity identity_of_descriptor(int fd) {
  struct stat st{};
  if (::fstat(fd, &st) != 0) return {};
  return {st.st_dev, st.st_ino, true};
}

// True when another process holds an exclusive lock on the file at `path`, as HDF5 does on a
// file it has open for writing. A missing file is held by nobody.
inline bool locked_by_another_writer(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // releases the shared lock, if it was taken
  return held;
}

}  // namespace chute
