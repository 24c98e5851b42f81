#include "log.hpp"

#include <cstdio>
#include <stdexcept>

namespace ertvr::service {

LogLevel parseLogLevel(const std::string& name) {
    if (name == "error") return LogLevel::Error;
    if (name == "warn") return LogLevel::Warn;
    if (name == "info") return LogLevel::Info;
    if (name == "debug") return LogLevel::Debug;
    throw std::invalid_argument("log level: expected error, warn, info or debug, got '" + name + "'");
}

void Logger::write(LogLevel level, const char* format, va_list args) const {
    if (!enabled(level)) return;
    static const char* const names[] = {"error", "warn", "info", "debug"};
    char text[2048];
    std::vsnprintf(text, sizeof text, format, args);
    // One fprintf per line, so lines of concurrent processes do not interleave mid-line.
    std::fprintf(stderr, "[%s] %s: %s\n", name_.c_str(), names[static_cast<int>(level)], text);
}

#define ERTVR_LOG_METHOD(method, level)             \
    void Logger::method(const char* format, ...) const { \
        va_list args;                                 \
        va_start(args, format);                       \
        write(level, format, args);                   \
        va_end(args);                                 \
    }
ERTVR_LOG_METHOD(error, LogLevel::Error)
ERTVR_LOG_METHOD(warn, LogLevel::Warn)
ERTVR_LOG_METHOD(info, LogLevel::Info)
ERTVR_LOG_METHOD(debug, LogLevel::Debug)
#undef ERTVR_LOG_METHOD

}  // namespace ertvr::service
