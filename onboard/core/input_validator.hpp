// Checks every input message's values before anything uses them: finite,
// in range, sizes consistent and within the configured maxima, and utime
// non-decreasing per channel. Holds only the last accepted utime per channel.
#pragma once

#include "inputs.hpp"
#include "rejection.hpp"

namespace r2d {

struct ValidationLimits {
  int max_width;
  int max_height;
  int64_t max_bytes;
};

class InputValidator {
 public:
  explicit InputValidator(const ValidationLimits& limits) : limits_(limits) {}

  // On kAccepted the channel's last utime advances; on a rejection nothing
  // changes, so one bad message cannot poison the ones after it.
  Reason check(const DepthFrameView& f);
  Reason check(const PoseSample& p);
  Reason check(const ChassisSample& c);

  const ValidationLimits& limits() const { return limits_; }

 private:
  ValidationLimits limits_;
  int64_t last_depth_ = 0, last_pose_ = 0, last_chassis_ = 0;
};

// PNG signature and IHDR check without decoding: a 16-bit greyscale image of
// the declared size. Returns false for anything else.
bool png_header_matches(const uint8_t* data, size_t nbytes, int width, int height);

}  // namespace r2d
