#include "depth_frame_codec.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace r2d {

void encode_depth_frame(const CameraConfig& cam, int64_t utime, const std::vector<uint16_t>& counts,
                        bool png, depth_frame_t* f) {
  if (counts.size() != static_cast<size_t>(cam.width) * static_cast<size_t>(cam.height)) {
    throw std::runtime_error("depth image size does not match the camera");
  }
  f->utime = utime;
  f->width = cam.width;
  f->height = cam.height;
  f->fx = cam.fx;
  f->fy = cam.fy;
  f->cx = cam.cx;
  f->cy = cam.cy;
  f->metres_per_unit = cam.metres_per_unit;
  if (png) {
    const cv::Mat img(cam.height, cam.width, CV_16UC1, const_cast<uint16_t*>(counts.data()));
    // Level 3: most of the size gain at a fraction of the time of level 9.
    if (!cv::imencode(".png", img, f->data, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
      throw std::runtime_error("PNG encoding of a depth frame failed");
    }
    f->encoding = depth_frame_t::ENCODING_PNG_U16;
  } else {
    f->data.resize(counts.size() * 2);
    for (size_t i = 0; i < counts.size(); ++i) {
      f->data[2 * i] = static_cast<uint8_t>(counts[i] & 0xff);
      f->data[2 * i + 1] = static_cast<uint8_t>(counts[i] >> 8);
    }
    f->encoding = depth_frame_t::ENCODING_RAW_U16;
  }
  f->nbytes = static_cast<int32_t>(f->data.size());
}

}  // namespace r2d
