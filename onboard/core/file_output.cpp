#include "file_output.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace r2d {

bool is_plain_text(const std::string& s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') return false;
    if (c == 0x7f) return false;
  }
  return true;
}

std::string hex64(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

void refuse_to_replace(const std::string& path, bool force) {
  struct stat st {};
  if (!force && ::stat(path.c_str(), &st) == 0) {
    throw std::runtime_error(path + " exists; pass --force to replace it");
  }
}

std::string temporary_path_for(const std::string& path) {
  remove_stale_partials(path);
  return path + ".partial." + std::to_string(::getpid());
}

void remove_stale_partials(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = target.filename().string() + ".partial.";
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string pid_text = name.substr(prefix.size());
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(pid_text.c_str(), nullptr, 10);
    if (pid <= 0 || pid == ::getpid() || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH)
      continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

namespace {

[[noreturn]] void fail_write(const std::string& path, int err) {
  throw std::runtime_error("cannot write " + path + ": " + std::strerror(err));
}

// fsync of the directory holding `path`, so that a rename survives power loss.
void sync_parent(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// The last step of every file writer: `tmp` is complete and synced.
void rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    fail_write(path, err);
  }
  sync_parent(path);
}

}  // namespace

void commit_temporary(const std::string& tmp, const std::string& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  const int err = errno;
  if (fd >= 0) ::close(fd);
  if (!synced) {
    std::remove(tmp.c_str());
    fail_write(path, err);
  }
  rename_into_place(tmp, path);
}

void write_file_atomically(const std::string& path, const std::string& bytes, bool force) {
  refuse_to_replace(path, force);
  const std::string tmp = temporary_path_for(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail_write(path, errno);
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      std::remove(tmp.c_str());
      fail_write(path, err);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    fail_write(path, err);
  }
  rename_into_place(tmp, path);
}

void write_directory_atomically(const std::string& dir, bool force,
                                const std::function<void(const std::string& tmp)>& fill) {
  namespace fs = std::filesystem;
  if (fs::exists(dir) && !force)
    throw std::runtime_error(dir + " exists; pass --force to replace it");
  const std::string tmp = temporary_path_for(dir);
  fs::remove_all(tmp);
  try {
    fs::create_directories(tmp);
    fill(tmp);
    sync_parent(tmp + "/x");  // the temporary directory's entries
    if (fs::exists(dir)) {
      // One atomic exchange: at no moment is there no `dir`.
      if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) != 0) {
        if (errno != EINVAL && errno != ENOSYS) fail_write(dir, errno);
        // A file system without exchange: two renames, with a moment between.
        const std::string old = dir + ".replaced." + std::to_string(::getpid());
        fs::rename(dir, old);
        fs::rename(tmp, dir);
        fs::remove_all(old);
      } else {
        fs::remove_all(tmp);  // now the old directory
      }
    } else {
      fs::rename(tmp, dir);
    }
    sync_parent(dir);
  } catch (const fs::filesystem_error& e) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw std::runtime_error("cannot write " + dir + ": " + e.code().message());
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace r2d
