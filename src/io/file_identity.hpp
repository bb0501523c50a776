#pragma once
// What the writer needs to know of the output file beyond HDF5: whether another process holds
// it open for writing (HDF5's own lock, an flock), and whether the path still names the file
// the run writes (a removed folder or a replaced file would otherwise end in a "completed" run
// with no file), and whether an output may replace what its path names.

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "core/file_kind.hpp"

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

// A file a command reads, and how a message names it ("the scene file", "the run it reads").
struct InputFile {
  std::string path;
  std::string role;
};

// Throws IoError, naming `output`, when writing it would destroy what it names: one of the
// command's `inputs` (the same device and inode, so a hard link or a symlink to it too), or
// anything but a regular file (a device, a FIFO, a directory, a socket), which a rename would
// put a regular file in place of. A missing output passes; what is there is left as it is.
inline void refuse_unsafe_output(const std::string& output, const std::vector<InputFile>& inputs) {
  const FileIdentity target = identity_of(output);
  if (!target.exists) return;
  for (const InputFile& input : inputs)
    if (!input.path.empty() && identity_of(input.path) == target)
      throw IoError("output file " + output + " is " + input.role +
                    (output == input.path ? "" : ", " + input.path + " (the same file)") +
                    "; it is left as it is: choose another -o");
  std::error_code ec;
  const std::filesystem::file_type type = std::filesystem::status(output, ec).type();
  if (type != std::filesystem::file_type::regular)
    throw IoError("output file " + output + " is " + std::string(file_kind(type)) +
                  ", not a regular file; it is left as it is: choose another -o");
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

// Why an existing `path` is not replaced without --overwrite: a directory is never replaced at
// all, so --overwrite is no advice for one.
inline std::string existing_output_refusal(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    return "output " + path + " is a directory; give -o a file name (e.g. " +
           (path.empty() || path.back() == '/' ? path : path + "/") + "run.h5)";
  return "output file " + path + " exists; pass --overwrite to replace it";
}

// Copies the file at `from` to a new file `to` (which must not exist), flushed to the disk.
// Returns "" on success, else the reason (the partial copy is removed).
inline std::string copy_whole_file(const std::string& from, const std::string& to) {
  const int in = ::open(from.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) return std::strerror(errno);
  const int out = ::open(to.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (out < 0) {
    const std::string why = std::strerror(errno);
    ::close(in);
    return why;
  }
  std::string why;
  std::vector<char> buffer(1 << 20);
  while (why.empty()) {
    const ssize_t got = ::read(in, buffer.data(), buffer.size());
    if (got == 0) break;
    if (got < 0) {
      if (errno != EINTR) why = std::strerror(errno);
      continue;
    }
    for (ssize_t done = 0; done < got && why.empty();) {
      const ssize_t put = ::write(out, buffer.data() + done, static_cast<std::size_t>(got - done));
      if (put < 0 && errno != EINTR) why = std::strerror(errno);
      if (put > 0) done += put;
    }
  }
  if (why.empty() && ::fsync(out) != 0) why = std::strerror(errno);
  if (::close(out) != 0 && why.empty()) why = std::strerror(errno);
  ::close(in);
  if (!why.empty()) ::unlink(to.c_str());
  return why;
}

}  // namespace chute
