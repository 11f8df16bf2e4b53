// Turns a depth frame's payload into pixel counts in a buffer sized once:
// raw little-endian uint16 is copied, 16-bit greyscale PNG is inflated with
// zlib into preallocated memory (no allocation per frame, unlike a general
// image library).
#pragma once

#include <zlib.h>

#include <cstdint>
#include <vector>

#include "core/inputs.hpp"

namespace r2d {

class DepthImageDecoder {
 public:
  DepthImageDecoder(int max_width, int max_height);
  ~DepthImageDecoder();
  DepthImageDecoder(const DepthImageDecoder&) = delete;
  DepthImageDecoder& operator=(const DepthImageDecoder&) = delete;

  // Decodes f into counts() (width * height values, row-major). Returns
  // false, leaving a reason in error(), for anything malformed.
  bool decode(const DepthFrameView& f);
  const uint16_t* counts() const { return counts_.data(); }
  const char* error() const { return error_; }
  size_t bytes() const { return counts_.capacity() * 2 + filtered_.capacity(); }

 private:
  bool decode_png(const uint8_t* d, size_t n, int w, int h);
  int max_w_, max_h_;
  std::vector<uint16_t> counts_;
  std::vector<uint8_t> filtered_;  // inflated scanlines, each with its filter byte
  z_stream z_{};
  bool z_ready_ = false;
  const char* error_ = "";
};

}  // namespace r2d
