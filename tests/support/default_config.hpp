// The shipped default configuration, loaded once per test process.
#pragma once

#include "core/config.hpp"

namespace r2d::test {

inline const Config& default_config() {
  static const Config c = load_config(R2D_SOURCE_DIR "/config/r2d-default.yaml");
  return c;
}

}  // namespace r2d::test
