#include "log.h"

#include <spdlog/logger.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/ostream_sink.h>

namespace fieldsense::runner {
namespace {

// "%*": nothing for info and below, "<level>: " for warnings and errors.
class LevelPrefix final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    if (msg.level < spdlog::level::warn) return;
    const spdlog::string_view_t name = spdlog::level::to_string_view(msg.level);
    dest.append(name.data(), name.data() + name.size());
    dest.push_back(':');
    dest.push_back(' ');
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<LevelPrefix>(); }
};

}  // namespace

std::shared_ptr<spdlog::logger> make_cli_logger(std::ostream& err) {
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(err, true);
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<LevelPrefix>('*').set_pattern("fieldsense: %*%v");
  sink->set_formatter(std::move(formatter));
  auto log = std::make_shared<spdlog::logger>("fieldsense", std::move(sink));
  log->set_level(spdlog::level::info);
  log->flush_on(spdlog::level::trace);
  return log;
}

LogStream::LogStream(std::shared_ptr<spdlog::logger> log) : std::ostream(nullptr), buf_(std::move(log)) { rdbuf(&buf_); }

LogStream::~LogStream() { buf_.emit(); }

void LogStream::Buf::emit() {
  if (line_.empty()) return;
  log_->info(line_);
  line_.clear();
}

LogStream::Buf::int_type LogStream::Buf::overflow(int_type c) {
  if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
  if (traits_type::to_char_type(c) == '\n') emit();
  else line_.push_back(traits_type::to_char_type(c));
  return c;
}

std::streamsize LogStream::Buf::xsputn(const char* s, std::streamsize n) {
  for (std::streamsize i = 0; i < n; ++i) overflow(traits_type::to_int_type(s[i]));
  return n;
}

}  // namespace fieldsense::runner
