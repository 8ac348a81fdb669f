#include "experiment/run_directory.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>

#include "fieldsense/error.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;
namespace {

const char* const kRunFiles[] = {"config.yaml", "config.yaml.tmp", "metrics.csv",  "views.csv",  "parameters.csv", "belief.h5",      "belief.pvd",
                                 "summary.json", "report.md",   "figure.png", "figure.svg",     "figure.gp",      "figure.log",
                                 "checkpoint.h5", "checkpoint.h5.tmp"};

bool is_run_file(const fs::path& name) {
  static const std::regex series(R"(belief_[0-9]+\.vtp)");
  for (const char* f : kRunFiles)
    if (name == f) return true;
  return std::regex_match(name.string(), series);
}

std::string holder(const fs::path& lock_file) {
  std::ifstream in(lock_file);
  std::string pid;
  std::getline(in, pid);
  return pid.empty() ? "" : " (pid " + pid + ")";
}

}  // namespace

RunDirectoryLock::RunDirectoryLock(const std::string& directory) {
  fs::create_directories(directory);
  const fs::path lock_file = fs::path(directory) / ".lock";
  fd_ = ::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(directory + ": cannot open its lock file .lock: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw InputError(directory + ": another fieldsense run is writing there" + holder(lock_file) +
                       "; wait for it to end or choose another -o");
    throw InputError(directory + ": cannot lock it: " + std::strerror(e));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::write(fd_, pid.data(), pid.size()) < 0) {
    // the pid is only for the message above; the lock is what counts
  }
}

RunDirectoryLock::~RunDirectoryLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

void check_run_directory(const std::string& directory, bool resume, bool overwrite, bool ours) {
  const fs::path dir(directory);
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) throw InputError(directory + ": exists and is not a directory");
  const fs::path lock_file = dir / ".lock";
  if (!ours && fs::exists(lock_file, ec)) {
    const int fd = ::open(lock_file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      const bool busy = ::flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
      ::close(fd);
      if (busy)
        throw InputError(directory + ": another fieldsense run is writing there" + holder(lock_file) +
                         "; wait for it to end or choose another -o");
    }
  }
  if (resume || overwrite) return;
  if (fs::exists(dir / "summary.json", ec))
    throw InputError(directory + ": holds a complete run (summary.json); choose another -o, or --overwrite to replace it");
  if (fs::exists(dir / "checkpoint.h5", ec))
    throw InputError(directory + ": holds an interrupted run (checkpoint.h5); continue it with `fieldsense run --resume " + directory +
                     "`, or --overwrite to replace it");
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (is_run_file(entry.path().filename()))
      throw InputError(directory + ": holds files of an earlier run (" + entry.path().filename().string() +
                       "); choose another -o, or --overwrite to replace them");
}

void remove_run_files(const std::string& directory) {
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (const auto& entry : fs::directory_iterator(directory, ec))
    if (is_run_file(entry.path().filename())) doomed.push_back(entry.path());
  for (const auto& p : doomed) fs::remove(p);
}

}  // namespace fieldsense::runner
