// Encodes a planner's pose query, as the tests and benchmarks send it.
#pragma once

#include <cstdint>
#include <r2d/pose_query_t.hpp>
#include <vector>

namespace r2d::test {

inline std::vector<uint8_t> encode_pose_query(int64_t request_id,
                                              const std::vector<query_pose_t>& poses) {
  pose_query_t q;
  q.utime = 1;
  q.request_id = request_id;
  q.nposes = static_cast<int32_t>(poses.size());
  q.poses = poses;
  std::vector<uint8_t> b(static_cast<size_t>(q.getEncodedSize()));
  q.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

}  // namespace r2d::test
