#include "io/file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "fieldsense/error.h"

namespace fieldsense::runner {

FileLock::FileLock(const std::string& lock_file, const std::string& what, const std::function<void(const std::string&)>& on_wait) {
  fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(what + ": cannot open its lock file " + lock_file + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    int e = errno;
    if (e == EWOULDBLOCK && on_wait) {
      on_wait(holder(lock_file));
      while (::flock(fd_, LOCK_EX) != 0 && errno == EINTR) {
      }
      e = 0;
    }
    if (e != 0) {
      ::close(fd_);
      fd_ = -1;
      if (e == EWOULDBLOCK) throw InputError(what + ": another fieldsense is writing there" + holder(lock_file));
      throw InputError(what + ": cannot lock " + lock_file + ": " + std::strerror(e));
    }
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::write(fd_, pid.data(), pid.size()) < 0) {
    // the pid is only for messages; the lock is what counts
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

std::string FileLock::holder(const std::string& lock_file) {
  std::ifstream in(lock_file);
  std::string pid;
  std::getline(in, pid);
  return pid.empty() ? "" : " (pid " + pid + ")";
}

bool FileLock::busy(const std::string& lock_file) {
  const int fd = ::open(lock_file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);
  return held;
}

}  // namespace fieldsense::runner
