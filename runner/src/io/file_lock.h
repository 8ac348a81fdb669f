// An advisory lock (flock) on a lock file, held while the object lives and
// released when the process ends, however it ends. The file holds the
// holder's pid for messages.
#pragma once

#include <functional>
#include <string>

namespace fieldsense::runner {

class FileLock {
 public:
  /// Locks `lock_file` (created if needed). When another process holds it,
  /// `on_busy(holder)` is called (holder: " (pid N)" or ""): it throws to
  /// refuse, or returns to wait for the lock.
  FileLock(const std::string& lock_file, const std::function<void(const std::string& holder)>& on_busy);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

  /// " (pid N)" of the process holding `lock_file`, or "".
  static std::string holder(const std::string& lock_file);
  /// Whether another process holds `lock_file` now (touches nothing).
  static bool busy(const std::string& lock_file);

 private:
  int fd_ = -1;
};

}  // namespace fieldsense::runner
