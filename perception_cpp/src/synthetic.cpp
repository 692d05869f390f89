#include "unoperception/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
}

namespace unop {

namespace {
struct TagImage {
  int total = 0;          // cells across, including the white border
  int at_border = 0;      // cells across the black border
  std::vector<uint8_t> px;  // total x total, row 0 = top of the printed tag
};

TagImage tag_image(const std::string& family, int id) {
  apriltag_family_t* tf = nullptr;
  void (*destroy)(apriltag_family_t*) = nullptr;
  if (family == "tag36h11") tf = tag36h11_create(), destroy = tag36h11_destroy;
  else if (family == "tag25h9") tf = tag25h9_create(), destroy = tag25h9_destroy;
  else if (family == "tag16h5") tf = tag16h5_create(), destroy = tag16h5_destroy;
  else throw std::invalid_argument("render: unsupported family " + family);
  if (id < 0 || static_cast<uint32_t>(id) >= tf->ncodes) {
    destroy(tf);
    throw std::invalid_argument("render: id out of range");
  }
  image_u8_t* im = apriltag_to_image(tf, id);
  TagImage t;
  t.total = tf->total_width;
  t.at_border = tf->width_at_border;
  t.px.resize(static_cast<size_t>(t.total) * t.total);
  for (int r = 0; r < t.total; ++r)
    for (int c = 0; c < t.total; ++c) t.px[r * t.total + c] = im->buf[r * im->stride + c];
  image_u8_destroy(im);
  destroy(tf);
  return t;
}
}  // namespace

CameraModel top_camera(int width, int height, double f, double h, double tilt_x, double tilt_y) {
  CameraModel c;
  c.camera = "top";
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  cv::Matx33d R0(1, 0, 0, 0, -1, 0, 0, 0, -1);  // columns: camera axes in the table frame
  double a = tilt_x, b = tilt_y;
  cv::Matx33d Rx(1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a));
  cv::Matx33d Ry(std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b));
  cv::Matx33d R = Rx * Ry * R0;
  c.table_from_camera = cv::Matx44d::eye();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c.table_from_camera(i, j) = R(i, j);
  c.table_from_camera(2, 3) = h;
  return c;
}

cv::Point2d project(const CameraModel& cam, const cv::Vec3d& p) {
  cv::Vec3d pc = cam.R().t() * (p - cam.t());
  std::vector<cv::Point3d> obj{cv::Point3d(pc[0], pc[1], pc[2])};
  std::vector<cv::Point2d> img;
  cv::Mat D = cam.distortion.empty() ? cv::Mat() : cv::Mat(cam.distortion, false);
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(cam.K()), D, img);
  return img[0];
}

cv::Mat render_scene(const CameraModel& cam, const std::vector<SceneTag>& tags, const RenderOptions& opt) {
  cv::Mat img(cam.height, cam.width, CV_64FC1, cv::Scalar(opt.background));
  const int ss = std::max(1, opt.supersample);
  const cv::Matx33d R = cam.R();
  const cv::Vec3d o = cam.t();
  for (const SceneTag& st : tags) {
    TagImage ti = tag_image(opt.family, st.id);
    const double cell = st.size_m / ti.at_border;
    const double half = 0.5 * ti.total * cell;
    const double cy = std::cos(st.yaw), sy = std::sin(st.yaw);
    const cv::Vec3d xa(cy, sy, 0), ya(sy, -cy, 0);  // tag +x, +y (down on the print) in the table
    const cv::Vec3d centre(st.x, st.y, st.z);
    // bounding box of the whole tag (white border included) in the image
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (double u : {-half, 0.0, half})
      for (double v : {-half, 0.0, half}) {
        cv::Point2d p = project(cam, centre + u * xa + v * ya);
        x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
      }
    int c0 = std::max(0, static_cast<int>(std::floor(x0)) - 3), c1 = std::min(cam.width - 1, static_cast<int>(std::ceil(x1)) + 3);
    int r0 = std::max(0, static_cast<int>(std::floor(y0)) - 3), r1 = std::min(cam.height - 1, static_cast<int>(std::ceil(y1)) + 3);
    if (c0 > c1 || r0 > r1) continue;
    // sample positions (pixel centres at integers; samples spread over [-0.5, 0.5))
    std::vector<cv::Point2d> px;
    px.reserve(static_cast<size_t>(c1 - c0 + 1) * (r1 - r0 + 1) * ss * ss);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        for (int i = 0; i < ss; ++i)
          for (int j = 0; j < ss; ++j) px.emplace_back(c - 0.5 + (j + 0.5) / ss, r - 0.5 + (i + 0.5) / ss);
    std::vector<cv::Point2d> n = normalize_pixels(cam, px);
    size_t k = 0;
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        double acc = 0;
        int inside = 0;
        for (int s = 0; s < ss * ss; ++s, ++k) {
          cv::Vec3d d = R * cv::Vec3d(n[k].x, n[k].y, 1.0);
          double t = (st.z - o[2]) / d[2];
          cv::Vec3d q = o + t * d - centre;
          double u = q.dot(xa) / cell + 0.5 * ti.total, v = q.dot(ya) / cell + 0.5 * ti.total;
          int col = static_cast<int>(std::floor(u)), row = static_cast<int>(std::floor(v));
          if (t > 0 && col >= 0 && row >= 0 && col < ti.total && row < ti.total) {
            acc += ti.px[row * ti.total + col] ? opt.white : opt.black;
            ++inside;
          }
        }
        if (inside) {
          double& dst = img.at<double>(r, c);
          dst = (acc + dst * (ss * ss - inside)) / (ss * ss);
        }
      }
  }
  if (opt.noise_sigma > 0) {
    cv::RNG rng(opt.seed);
    cv::Mat noise(img.size(), CV_64FC1);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, opt.noise_sigma);
    img += noise;
  }
  cv::Mat out;
  img.convertTo(out, CV_8UC1);  // rounds and saturates
  return out;
}

}  // namespace unop
