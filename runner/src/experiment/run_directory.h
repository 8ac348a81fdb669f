// A run directory belongs to one run at a time. A second `fieldsense run`
// into a directory another is writing is refused before it touches a file
// (an advisory lock on DIR/.lock, released when the process ends, however
// it ends); a directory that already holds a run — complete or interrupted
// — is refused unless the run resumes it or is told to overwrite it, and
// then only the files a run writes are removed (stale belief_*.vtp
// included).
#pragma once

#include <memory>
#include <string>

namespace fieldsense::runner {

class FileLock;

class RunDirectoryLock {
 public:
  /// Creates `directory` if needed and locks it; InputError naming the
  /// directory (and the holder's pid) when another process holds it.
  explicit RunDirectoryLock(const std::string& directory);
  ~RunDirectoryLock();
  RunDirectoryLock(const RunDirectoryLock&) = delete;
  RunDirectoryLock& operator=(const RunDirectoryLock&) = delete;

 private:
  std::unique_ptr<FileLock> lock_;
};

/// Throws InputError when `directory` cannot take a new run (not
/// `resume`): another run is writing there, or it holds one and not
/// `overwrite`. Touches nothing: the command calls it before the ground
/// truth, the run again under its lock.
/// `ours`: the caller holds the lock (the lock is not checked).
void check_run_directory(const std::string& directory, bool resume, bool overwrite, bool ours = false);

/// Removes the files a run writes from `directory` (nothing else).
void remove_run_files(const std::string& directory);

}  // namespace fieldsense::runner
