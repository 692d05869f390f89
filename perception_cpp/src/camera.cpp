#include "unoperception/camera.hpp"

#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "unoperception/contract.hpp"
#include "unoperception/json.hpp"

namespace unop {

cv::Matx33d CameraModel::R() const {
  const auto& T = table_from_camera;
  return {T(0, 0), T(0, 1), T(0, 2), T(1, 0), T(1, 1), T(1, 2), T(2, 0), T(2, 1), T(2, 2)};
}

cv::Vec3d CameraModel::t() const { return {table_from_camera(0, 3), table_from_camera(1, 3), table_from_camera(2, 3)}; }

std::string validate_camera(const CameraModel& c) {
  const int max_side = contract::camera_info::kMaxSide;
  if (c.width <= 0 || c.height <= 0 || c.width > max_side || c.height > max_side) return "image size out of range";
  for (double v : {c.fx, c.fy, c.cx, c.cy, c.table_height_m})
    if (!std::isfinite(v)) return "intrinsics not finite";
  if (!(c.fx > 0) || !(c.fy > 0)) return "focal length must be > 0";
  for (double v : c.distortion)
    if (!std::isfinite(v)) return "distortion not finite";
  size_t n = c.distortion.size();
  if (!(n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14))
    return "distortion must have 0, 4, 5, 8, 12 or 14 coefficients, got " + std::to_string(n);
  for (int i = 0; i < 16; ++i)
    if (!std::isfinite(c.table_from_camera.val[i])) return "table_from_camera not finite";
  const auto& T = c.table_from_camera;
  if (std::abs(T(3, 0)) > 1e-9 || std::abs(T(3, 1)) > 1e-9 || std::abs(T(3, 2)) > 1e-9 || std::abs(T(3, 3) - 1) > 1e-9)
    return "table_from_camera last row must be 0 0 0 1";
  cv::Matx33d R = c.R();
  cv::Matx33d E = R.t() * R - cv::Matx33d::eye();
  double err = 0;
  for (int i = 0; i < 9; ++i) err = std::max(err, std::abs(E.val[i]));
  if (err > 1e-4 || cv::determinant(R) < 0) return "table_from_camera rotation is not orthonormal";
  return "";
}

std::string parse_camera_info(const std::string& text, const std::string& expected_camera, CameraModel& out) {
  namespace f = contract::camera_info;
  json::Json v;
  try {
    v = json::parse(text);
  } catch (const json::JsonError& e) {
    return std::string("camera info: ") + e.what();
  }
  if (!v.is_object()) return "camera info: not a JSON object";
  auto field = [&](std::string_view k) { return json::find(v, k); };
  auto req_num = [&](std::string_view k, double& dst) -> std::string {
    const json::Json* x = field(k);
    if (!x || !x->is_number()) return "camera info: field " + std::string(k) + " missing or not a number";
    dst = x->get<double>();
    return "";
  };
  const json::Json* schema = field(f::kSchema);
  if (!schema || !schema->is_number() || schema->get<double>() != contract::kSchemaVersion)
    return "camera info: schema must be " + std::to_string(contract::kSchemaVersion);
  CameraModel c;
  if (const json::Json* cam = field(f::kCamera); cam && cam->is_string()) c.camera = cam->get<std::string>();
  else return "camera info: field " + std::string(f::kCamera) + " missing";
  if (!expected_camera.empty() && c.camera != expected_camera)
    return "camera info is for camera '" + c.camera + "', expected '" + expected_camera + "'";
  double w = 0, h = 0;
  for (auto [k, dst] : {std::pair<std::string_view, double*>{f::kWidth, &w}, {f::kHeight, &h}, {f::kFx, &c.fx},
                        {f::kFy, &c.fy}, {f::kCx, &c.cx}, {f::kCy, &c.cy}}) {
    std::string r = req_num(k, *dst);
    if (!r.empty()) return r;
  }
  if (w != std::floor(w) || h != std::floor(h) || w <= 0 || h <= 0 || w > f::kMaxSide || h > f::kMaxSide)
    return "camera info: " + std::string(f::kWidth) + "/" + std::string(f::kHeight) + " must be integers in 1.." +
           std::to_string(f::kMaxSide);
  c.width = static_cast<int>(w);
  c.height = static_cast<int>(h);
  if (const json::Json* d = field(f::kDistortion); d && !d->is_null()) {
    if (!d->is_array()) return "camera info: " + std::string(f::kDistortion) + " must be a list";
    for (const auto& e : *d) {
      if (!e.is_number()) return "camera info: " + std::string(f::kDistortion) + " must be numbers";
      c.distortion.push_back(e.get<double>());
    }
  }
  const std::string bad_T = "camera info: " + std::string(f::kTableFromCamera) + " must be " +
                            std::to_string(f::kTableFromCameraSize) + " numbers";
  const json::Json* T = field(f::kTableFromCamera);
  if (!T || !T->is_array() || T->size() != f::kTableFromCameraSize) return bad_T;
  for (size_t i = 0; i < f::kTableFromCameraSize; ++i) {
    if (!(*T)[i].is_number()) return bad_T;
    c.table_from_camera.val[i] = (*T)[i].get<double>();
  }
  if (const json::Json* th = field(f::kTableHeightM); th) {
    if (!th->is_number()) return "camera info: " + std::string(f::kTableHeightM) + " must be a number";
    c.table_height_m = th->get<double>();
  }
  std::string r = validate_camera(c);
  if (!r.empty()) return "camera info: " + r;
  // all-zero distortion is the same as none (skips the iterative undistortion)
  bool any = false;
  for (double d : c.distortion) any = any || d != 0.0;
  if (!any) c.distortion.clear();
  out = std::move(c);
  return "";
}

std::vector<cv::Point2d> normalize_pixels(const CameraModel& cam, const std::vector<cv::Point2d>& px) {
  std::vector<cv::Point2d> out(px.size());
  if (cam.distortion.empty()) {
    for (size_t i = 0; i < px.size(); ++i) out[i] = {(px[i].x - cam.cx) / cam.fx, (px[i].y - cam.cy) / cam.fy};
    return out;
  }
  if (px.empty()) return out;
  cv::Mat K(cam.K()), D(cam.distortion, false);
  cv::undistortPoints(px, out, K, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
  return out;
}

bool intersect_plane(const CameraModel& cam, const cv::Point2d& n, double plane_z, cv::Vec3d& out) {
  cv::Vec3d d = cam.R() * cv::Vec3d(n.x, n.y, 1.0);
  cv::Vec3d o = cam.t();
  if (std::abs(d[2]) < 1e-12) return false;
  double s = (plane_z - o[2]) / d[2];
  if (!(s > 0) || !std::isfinite(s)) return false;
  out = o + s * d;
  return true;
}

std::string planar_tag_pose(const CameraModel& cam, const std::array<cv::Point2d, 4>& corners_px, double plane_z,
                            Planar& out) {
  std::vector<cv::Point2d> px(corners_px.begin(), corners_px.end());
  std::vector<cv::Point2d> n = normalize_pixels(cam, px);
  // centre = intersection of the diagonals p0-p2 and p1-p3 (homogeneous lines)
  auto h = [](const cv::Point2d& p) { return cv::Vec3d(p.x, p.y, 1.0); };
  cv::Vec3d l02 = h(n[0]).cross(h(n[2]));
  cv::Vec3d l13 = h(n[1]).cross(h(n[3]));
  cv::Vec3d c = l02.cross(l13);
  if (std::abs(c[2]) < 1e-15) return "degenerate tag corners";
  cv::Point2d centre(c[0] / c[2], c[1] / c[2]);
  cv::Vec3d C, P[4];
  if (!intersect_plane(cam, centre, plane_z, C)) return "tag ray does not meet the tag plane";
  for (int i = 0; i < 4; ++i)
    if (!intersect_plane(cam, n[i], plane_z, P[i])) return "corner ray does not meet the tag plane";
  // +x: right edge minus left edge; +y (down on the tag): bottom edge minus top edge.
  cv::Vec3d xv = 0.5 * (P[1] + P[2]) - 0.5 * (P[0] + P[3]);
  cv::Vec3d yv = 0.5 * (P[0] + P[1]) - 0.5 * (P[2] + P[3]);
  // The tag faces up (z into the tag = -z of the table), so in the plane y_tag = Rot(-90°) x_tag,
  // i.e. x_tag = Rot(+90°) y_tag = (-y_y, y_x). Average both estimates of the x direction.
  double ax = xv[0] + (-yv[1]);
  double ay = xv[1] + yv[0];
  if (std::hypot(ax, ay) < 1e-12) return "degenerate tag corners";
  // A tag seen from below (mirrored) would flip the handedness: x and Rot(+90°) y then disagree.
  double cosang = (xv[0] * -yv[1] + xv[1] * yv[0]) / (std::hypot(xv[0], xv[1]) * std::hypot(yv[0], yv[1]) + 1e-300);
  if (cosang < 0.5) return "tag corners inconsistent with a tag facing the camera";
  out.x = C[0];
  out.y = C[1];
  out.theta = std::atan2(ay, ax);
  if (!std::isfinite(out.x) || !std::isfinite(out.y) || !std::isfinite(out.theta)) return "pose not finite";
  return "";
}

double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a < 0) a += 2 * M_PI;
  return a - M_PI;
}

Planar compose(const Planar& a, const Planar& b) {
  double c = std::cos(a.theta), s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap_angle(a.theta + b.theta)};
}

Planar inverse(const Planar& a) {
  double c = std::cos(a.theta), s = std::sin(a.theta);
  return {-(c * a.x + s * a.y), -(-s * a.x + c * a.y), wrap_angle(-a.theta)};
}

}  // namespace unop
