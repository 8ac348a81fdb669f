// The CLI's log: spdlog records on the command's error stream, one line each
// ("fieldsense: <message>", "fieldsense: warning: <message>", ...), flushed
// as they are written so that a log file or CI shows a run's progress live.
#pragma once

#include <iosfwd>
#include <memory>
#include <ostream>
#include <streambuf>
#include <string>

namespace spdlog {
class logger;
}

namespace fieldsense::runner {

/// A logger writing to `err` (an ostream sink: tests capture it), at info.
std::shared_ptr<spdlog::logger> make_cli_logger(std::ostream& err);

/// An ostream whose every completed line becomes one info record of
/// `log` (a partial last line at destruction too): for library functions
/// that report progress on a std::ostream (scenario_ground_truth).
class LogStream : public std::ostream {
 public:
  explicit LogStream(std::shared_ptr<spdlog::logger> log);
  ~LogStream() override;

 private:
  class Buf : public std::streambuf {
   public:
    explicit Buf(std::shared_ptr<spdlog::logger> log) : log_(std::move(log)) {}
    void emit();

   protected:
    int_type overflow(int_type c) override;
    std::streamsize xsputn(const char* s, std::streamsize n) override;

   private:
    std::shared_ptr<spdlog::logger> log_;
    std::string line_;
  };
  Buf buf_;
};

}  // namespace fieldsense::runner
