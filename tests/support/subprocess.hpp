// Starting, signalling and reaping the real executables an integration test
// drives (r2d-onboard, lcm-logger, lcm-logplayer), always with a time bound.
#pragma once

#include <string>
#include <vector>

namespace r2d::test {

class Subprocess {
 public:
  // Starts argv[0] (searched on PATH); stdout/stderr go to `log_path` if given.
  explicit Subprocess(const std::vector<std::string>& argv, const std::string& log_path = "");
  ~Subprocess();  // kills the child if it is still running
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  void signal(int sig);
  // Waits up to timeout_s; returns the exit code, 128+signal if killed by a
  // signal, or -1 on timeout (the child is then left running).
  int wait(double timeout_s);
  bool running();
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  int status_ = -1;
  bool reaped_ = false;
};

// Runs to completion with a time bound; returns the exit code or -1.
int run_command(const std::vector<std::string>& argv, double timeout_s,
                const std::string& log_path = "");

std::string make_temp_dir(const std::string& tag);
std::string read_file(const std::string& path);
void write_file(const std::string& path, const std::string& text);

}  // namespace r2d::test
