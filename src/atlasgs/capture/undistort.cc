#include "atlasgs/capture/undistort.h"

#include <algorithm>
#include <cmath>

#include "atlasgs/util/error.h"

namespace atlasgs {

DistortedCamera DistortedCamera::FromColmap(const ColmapCamera& c, const std::string& source) {
  DistortedCamera d;
  d.width = static_cast<int>(c.width);
  d.height = static_cast<int>(c.height);
  const std::vector<double>& q = c.params;
  auto need = [&](size_t n) {
    ATLASGS_CHECK(q.size() == n, source, ": camera ", c.camera_id, " (", c.model, ") has ", q.size(),
                  " parameters, expected ", n);
  };
  if (c.model == "SIMPLE_PINHOLE" || c.model == "SIMPLE_RADIAL" || c.model == "RADIAL") {
    need(c.model == "SIMPLE_PINHOLE" ? 3 : c.model == "SIMPLE_RADIAL" ? 4 : 5);
    d.fx = d.fy = q[0], d.cx = q[1], d.cy = q[2];
    d.model = c.model == "SIMPLE_PINHOLE" ? Model::kPinhole : Model::kRadial;
    for (size_t i = 3; i < q.size(); ++i) d.k[i - 3] = q[i];
  } else if (c.model == "PINHOLE" || c.model == "OPENCV" || c.model == "OPENCV_FISHEYE") {
    need(c.model == "PINHOLE" ? 4 : 8);
    d.fx = q[0], d.fy = q[1], d.cx = q[2], d.cy = q[3];
    if (c.model == "OPENCV") {
      d.model = Model::kOpenCv;
      d.k[0] = q[4], d.k[1] = q[5], d.p[0] = q[6], d.p[1] = q[7];
    } else if (c.model == "OPENCV_FISHEYE") {
      d.model = Model::kFisheye;
      for (int i = 0; i < 4; ++i) d.k[i] = q[4 + i];
    }
  } else {
    ATLASGS_CHECK(false, source, ": camera ", c.camera_id, " has the model ", c.model,
                  ", which is not undistorted here (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, "
                  "OPENCV_FISHEYE are)");
  }
  ATLASGS_CHECK(d.width > 0 && d.height > 0 && d.fx > 0 && d.fy > 0 && std::isfinite(d.fx) && std::isfinite(d.fy),
                source, ": camera ", c.camera_id, " has a non-positive size or focal length");
  return d;
}

Eigen::Vector2d DistortedCamera::Distort(const Eigen::Vector2d& xy) const {
  const double x = xy.x(), y = xy.y(), r2 = x * x + y * y;
  Eigen::Vector2d n = xy;
  switch (model) {
    case Model::kPinhole: break;
    case Model::kRadial: n *= 1 + k[0] * r2 + k[1] * r2 * r2; break;
    case Model::kOpenCv:
      n = xy * (1 + k[0] * r2 + k[1] * r2 * r2) +
          Eigen::Vector2d(2 * p[0] * x * y + p[1] * (r2 + 2 * x * x), p[0] * (r2 + 2 * y * y) + 2 * p[1] * x * y);
      break;
    case Model::kFisheye: {
      const double r = std::sqrt(r2);
      if (r > 1e-12) {
        const double t = std::atan(r), t2 = t * t;
        const double td = t * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
        n = xy * (td / r);
      }
      break;
    }
  }
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Intrinsics UndistortedIntrinsics(const DistortedCamera& c) {
  if (c.IsPinhole()) return Intrinsics{c.width, c.height, c.fx, c.fy, c.cx, c.cy};
  return Intrinsics{c.width, c.height, c.fx, c.fy, 0.5 * c.width, 0.5 * c.height};
}

ImageU8 UndistortImage(const ImageU8& image, const DistortedCamera& c, const Intrinsics& t,
                       std::vector<uint8_t>* valid) {
  ATLASGS_CHECK(image.width == c.width && image.height == c.height, "UndistortImage: image of ", image.width, " x ",
                image.height, " for a camera of ", c.width, " x ", c.height);
  const int ch = image.channels;
  ImageU8 out{t.width, t.height, ch, std::vector<uint8_t>(static_cast<size_t>(t.width) * t.height * ch, 0)};
  if (valid) valid->assign(static_cast<size_t>(t.width) * t.height, 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < t.height; ++y) {
    for (int x = 0; x < t.width; ++x) {
      const Eigen::Vector2d src = c.Distort({(x + 0.5 - t.cx) / t.fx, (y + 0.5 - t.cy) / t.fy});
      // Pixel centres sit at +0.5 (COLMAP's convention): the bilinear footprint starts half a pixel left.
      const double u = src.x() - 0.5, v = src.y() - 0.5;
      if (!(u >= -0.5 && v >= -0.5 && u <= c.width - 0.5 && v <= c.height - 0.5)) continue;
      const double uc = std::clamp(u, 0.0, c.width - 1.0), vc = std::clamp(v, 0.0, c.height - 1.0);
      const int u0 = std::min(static_cast<int>(uc), c.width - 2 < 0 ? 0 : c.width - 2);
      const int v0 = std::min(static_cast<int>(vc), c.height - 2 < 0 ? 0 : c.height - 2);
      const int u1 = std::min(u0 + 1, c.width - 1), v1 = std::min(v0 + 1, c.height - 1);
      const double a = uc - u0, b = vc - v0;
      for (int k = 0; k < ch; ++k) {
        const double s = (1 - a) * (1 - b) * image.at(u0, v0, k) + a * (1 - b) * image.at(u1, v0, k) +
                         (1 - a) * b * image.at(u0, v1, k) + a * b * image.at(u1, v1, k);
        out.at(x, y, k) = static_cast<uint8_t>(std::lround(std::clamp(s, 0.0, 255.0)));
      }
      if (valid) (*valid)[static_cast<size_t>(y) * t.width + x] = 1;
    }
  }
  return out;
}

}  // namespace atlasgs
