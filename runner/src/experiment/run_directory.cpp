#include "experiment/run_directory.h"


#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>

#include "fieldsense/error.h"
#include "io/file_lock.h"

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

[[noreturn]] void refuse_busy(const std::string& directory, const std::string& holder) {
  throw InputError(directory + ": another fieldsense run is writing there" + holder + "; wait for it to end or choose another -o");
}

}  // namespace

RunDirectoryLock::RunDirectoryLock(const std::string& directory) {
  fs::create_directories(directory);
  lock_ = std::make_unique<FileLock>((fs::path(directory) / ".lock").string(),
                                     [&](const std::string& holder) { refuse_busy(directory, holder); });
}

RunDirectoryLock::~RunDirectoryLock() = default;

void check_run_directory(const std::string& directory, bool resume, bool overwrite, bool ours) {
  const fs::path dir(directory);
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) throw InputError(directory + ": exists and is not a directory");
  const fs::path lock_file = dir / ".lock";
  if (!ours && FileLock::busy(lock_file.string())) refuse_busy(directory, FileLock::holder(lock_file.string()));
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
