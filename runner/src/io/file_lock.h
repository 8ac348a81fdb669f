// An advisory lock (flock) on a lock file, held while the object lives and
// released when the process ends, however it ends. The file holds the
// holder's pid for messages.
#pragma once

#include <functional>
#include <string>

namespace fieldsense::runner {

class FileLock {
 public:
  /// Locks `lock_file` (created if needed). Without `on_wait`, a lock held
  /// elsewhere is an InputError naming `what`, the file and the holder's
  /// pid; with it, on_wait(holder) is called once and the lock is waited for.
  FileLock(const std::string& lock_file, const std::string& what, const std::function<void(const std::string&)>& on_wait = {});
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
