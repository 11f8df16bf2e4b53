// depth_frame_t payloads: from a camera's pixel counts to the wire format
// (raw little-endian uint16 or 16-bit PNG).
#pragma once

#include <cstdint>
#include <r2d/depth_frame_t.hpp>
#include <vector>

#include "core/config.hpp"

namespace r2d {

// Fills every field of `f` for an image of the configured camera; `counts`
// is row-major, one count of cam.metres_per_unit per pixel, 0 = no return.
// Throws std::runtime_error if PNG encoding fails.
void encode_depth_frame(const CameraConfig& cam, int64_t utime, const std::vector<uint16_t>& counts,
                        bool png, depth_frame_t* f);

}  // namespace r2d
