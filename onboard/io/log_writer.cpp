#include "log_writer.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/file_output.hpp"

namespace r2d {

LogWriter::LogWriter(const std::string& path, bool force) : path_(path) {
  refuse_to_replace(path, force);
  tmp_ = temporary_path_for(path);
  log_ = lcm_eventlog_create(tmp_.c_str(), "w");
  if (log_ == nullptr)
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
}

LogWriter::~LogWriter() {
  if (log_ != nullptr) {
    lcm_eventlog_destroy(log_);
    std::remove(tmp_.c_str());
  }
}

void LogWriter::write_raw(const std::string& channel, int64_t utime, const void* data, size_t len) {
  lcm_eventlog_event_t ev{};
  ev.eventnum = next_event_++;
  ev.timestamp = utime;
  ev.channellen = static_cast<int32_t>(channel.size());
  ev.datalen = static_cast<int32_t>(len);
  ev.channel = const_cast<char*>(channel.c_str());
  ev.data = const_cast<void*>(data);
  if (lcm_eventlog_write_event(log_, &ev) != 0) {
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  }
}

void LogWriter::commit() {
  // commit_temporary syncs the file before renaming it.
  const bool flushed = std::fflush(log_->f) == 0;
  lcm_eventlog_destroy(log_);
  log_ = nullptr;
  if (!flushed) {
    std::remove(tmp_.c_str());
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  }
  commit_temporary(tmp_, path_);
}

}  // namespace r2d
