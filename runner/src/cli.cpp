#include "fieldsense/runner/cli.h"

#include <omp.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <ostream>
#include <set>
#include <sstream>

#include <spdlog/logger.h>

#include "app/commands.h"
#include "app/log.h"
#include "fieldsense/blas.h"
#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/config_reader.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "fieldsense/version.h"

namespace fieldsense::runner {

std::string version_text() {
  std::ostringstream s;
  s << "fieldsense " << fieldsense::version() << " (commit " << fieldsense::git_commit() << ")\n"
    << "BLAS: " << describe(blas_info()) << "\n"
    << "OpenMP: " << omp_get_max_threads() << " threads (max), " << omp_get_num_procs() << " processors\n"
    << "Libraries: " << dependency_versions() << "\n";
  return s.str();
}

int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  // Parallelism comes from OpenMP above BLAS; BLAS threads only slow CHOLMOD
  // down when called from OpenMP work (docs/blas.md).
  set_blas_threads(1);

  CLI::App app{"fieldsense — active perception of temperature fields in robotic additive manufacturing",
               "fieldsense"};
  app.require_subcommand(0, 1);
  bool show_version = false;
  app.add_flag("--version", show_version, "Print version, git commit, BLAS in use and OpenMP threads");
  CommandContext ctx{out, err, {}, make_cli_logger(err)};
  add_inspect_command(app, ctx);
  add_simulate_command(app, ctx);
  add_import_command(app, ctx);
  add_robot_command(app, ctx);
  add_run_command(app, ctx);
  add_compare_command(app, ctx);

  // A first word that is not an option must be a command.
  if (args.size() > 1 && !args[1].empty() && args[1][0] != '-') {
    std::set<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) names.insert(sub->get_name());
    if (!names.count(args[1])) {
      const std::string near = closest_name(args[1], names);
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      err << "fieldsense: unknown command '" << args[1] << "'" << (near.empty() ? "" : " (did you mean '" + near + "'?)")
          << "; the commands: " << list << "\nRun 'fieldsense --help' for the commands and options.\n";
      return kExitUsage;
    }
  }

  std::vector<const char*> argv;
  argv.reserve(args.size());
  for (const auto& a : args) argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    err << "fieldsense: " << e.what() << "\nRun 'fieldsense --help' for the commands and options.\n";
    return kExitUsage;
  }

  try {
    if (show_version) {
      out << version_text();
      return kExitOk;
    }
    if (ctx.action) return ctx.action();
    out << app.help();
    return kExitOk;
  } catch (const StopRequested& e) {
    ctx.log->warn(e.what());
    return 128 + e.signal_number();
  } catch (const fieldsense::Error& e) {
    ctx.log->error(e.what());
    return kExitError;
  } catch (const std::filesystem::filesystem_error& e) {
    ctx.log->error(e.what());
    return kExitError;
  } catch (const std::bad_alloc&) {
    ctx.log->error("out of memory: the problem asked for is larger than this machine's memory (smaller sizes, a coarser spacing or cell)");
    return kExitError;
  } catch (const std::exception& e) {
    ctx.log->error(std::string("internal error: ") + e.what());
    return kExitError;
  }
}

}  // namespace fieldsense::runner
