#include "status_log.hpp"

#include "log_reader.hpp"

namespace r2d::test {

std::vector<status_t> read_status_log(const std::string& path, const std::string& channel,
                                      int* undecodable) {
  return read_messages<status_t>(path, channel, undecodable);
}

}  // namespace r2d::test
