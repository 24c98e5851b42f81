// Levelled logging to stderr for the services: "[ertvr-render 2] warn: ...". The level comes from
// --log-level or the ERTVR_LOG_LEVEL environment variable (error, warn, info, debug; default info).
#pragma once

#include <cstdarg>
#include <string>

namespace ertvr::service {

enum class LogLevel { Error = 0, Warn = 1, Info = 2, Debug = 3 };

// Parses a level name; throws std::invalid_argument naming the accepted ones.
LogLevel parseLogLevel(const std::string& name);

class Logger {
public:
    Logger(std::string name, LogLevel level) : name_(std::move(name)), level_(level) {}
    void setName(std::string name) { name_ = std::move(name); }
    bool enabled(LogLevel level) const { return level <= level_; }

    [[gnu::format(printf, 2, 3)]] void error(const char* format, ...) const;
    [[gnu::format(printf, 2, 3)]] void warn(const char* format, ...) const;
    [[gnu::format(printf, 2, 3)]] void info(const char* format, ...) const;
    [[gnu::format(printf, 2, 3)]] void debug(const char* format, ...) const;

private:
    void write(LogLevel level, const char* format, va_list args) const;
    std::string name_;
    LogLevel level_;
};

}  // namespace ertvr::service
