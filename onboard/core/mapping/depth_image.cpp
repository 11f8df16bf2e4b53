#include "depth_image.hpp"

#include <cstdlib>
#include <cstring>

namespace r2d {

namespace {

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

int paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

DepthImageDecoder::DepthImageDecoder(int max_width, int max_height)
    : max_w_(max_width), max_h_(max_height) {
  counts_.resize(static_cast<size_t>(max_width) * max_height);
  filtered_.resize(static_cast<size_t>(max_height) * (1 + 2 * static_cast<size_t>(max_width)));
  // inflateInit allocates its state and window once; inflateReset reuses them.
  z_ready_ = inflateInit(&z_) == Z_OK;
}

DepthImageDecoder::~DepthImageDecoder() {
  if (z_ready_) inflateEnd(&z_);
}

bool DepthImageDecoder::decode(const DepthFrameView& f) {
  if (f.width <= 0 || f.height <= 0 || f.width > max_w_ || f.height > max_h_) {
    error_ = "image larger than the decoder's buffers";
    return false;
  }
  const size_t n = static_cast<size_t>(f.width) * f.height;
  if (f.encoding == static_cast<int8_t>(DepthEncoding::kRawU16)) {
    if (f.nbytes != 2 * n) {
      error_ = "raw payload size";
      return false;
    }
    for (size_t i = 0; i < n; ++i) {
      counts_[i] = static_cast<uint16_t>(f.data[2 * i] | (f.data[2 * i + 1] << 8));
    }
    return true;
  }
  if (f.encoding == static_cast<int8_t>(DepthEncoding::kPngU16)) {
    return decode_png(f.data, f.nbytes, f.width, f.height);
  }
  error_ = "unknown encoding";
  return false;
}

bool DepthImageDecoder::decode_png(const uint8_t* d, size_t n, int w, int h) {
  static constexpr uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!z_ready_) {
    error_ = "zlib unavailable";
    return false;
  }
  if (n < 33 || std::memcmp(d, kSig, 8) != 0) {
    error_ = "not a PNG";
    return false;
  }
  const size_t stride = 1 + 2 * static_cast<size_t>(w);
  const size_t want = stride * static_cast<size_t>(h);
  inflateReset(&z_);
  z_.next_out = filtered_.data();
  z_.avail_out = static_cast<uInt>(want);
  bool header = false, done = false;
  size_t at = 8;
  while (at + 12 <= n && !done) {
    const uint32_t len = be32(d + at);
    const uint8_t* type = d + at + 4;
    if (len > n - at - 12) {
      error_ = "PNG chunk runs past the payload";
      return false;
    }
    const uint8_t* body = d + at + 8;
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (len != 13 || be32(body) != static_cast<uint32_t>(w) ||
          be32(body + 4) != static_cast<uint32_t>(h) || body[8] != 16 || body[9] != 0 ||
          body[12] != 0) {
        error_ = "PNG is not a non-interlaced 16-bit grey image of the declared size";
        return false;
      }
      header = true;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      if (!header) {
        error_ = "PNG data before its header";
        return false;
      }
      z_.next_in = const_cast<Bytef*>(body);
      z_.avail_in = len;
      while (z_.avail_in > 0) {
        const int rc = inflate(&z_, Z_NO_FLUSH);
        if (rc == Z_STREAM_END) break;
        if (rc != Z_OK) {
          error_ = "PNG data does not inflate";
          return false;
        }
        if (z_.avail_out == 0 && z_.avail_in > 0) {
          error_ = "PNG holds more data than its size";
          return false;
        }
      }
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      done = true;
    }
    at += 12 + len;
  }
  if (!header || z_.total_out != want) {
    error_ = "PNG data shorter than its size";
    return false;
  }
  // Undo the per-row filters (bytes per pixel = 2), then big-endian -> host.
  const size_t row_bytes = 2 * static_cast<size_t>(w);
  for (int y = 0; y < h; ++y) {
    uint8_t* row = filtered_.data() + static_cast<size_t>(y) * stride;
    const uint8_t filter = row[0];
    uint8_t* cur = row + 1;
    const uint8_t* prev = y > 0 ? cur - stride : nullptr;
    // One loop per filter type keeps the per-byte work branch-free.
    switch (prev ? filter : (filter == 2 ? 0 : filter == 4 ? 1 : filter)) {
      case 0: break;
      case 1:
        for (size_t i = 2; i < row_bytes; ++i) cur[i] = static_cast<uint8_t>(cur[i] + cur[i - 2]);
        break;
      case 2:
        for (size_t i = 0; i < row_bytes; ++i) cur[i] = static_cast<uint8_t>(cur[i] + prev[i]);
        break;
      case 3:
        if (prev) {
          for (size_t i = 0; i < 2; ++i) cur[i] = static_cast<uint8_t>(cur[i] + prev[i] / 2);
          for (size_t i = 2; i < row_bytes; ++i) {
            cur[i] = static_cast<uint8_t>(cur[i] + (cur[i - 2] + prev[i]) / 2);
          }
        } else {
          for (size_t i = 2; i < row_bytes; ++i)
            cur[i] = static_cast<uint8_t>(cur[i] + cur[i - 2] / 2);
        }
        break;
      case 4:
        for (size_t i = 0; i < 2; ++i) cur[i] = static_cast<uint8_t>(cur[i] + prev[i]);
        for (size_t i = 2; i < row_bytes; ++i) {
          cur[i] = static_cast<uint8_t>(cur[i] + paeth(cur[i - 2], prev[i], prev[i - 2]));
        }
        break;
      default: error_ = "unknown PNG filter"; return false;
    }
    uint16_t* out = counts_.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) out[x] = static_cast<uint16_t>((cur[2 * x] << 8) | cur[2 * x + 1]);
  }
  return true;
}

}  // namespace r2d
