// Camera model (CameraInfo of the UNO Push contract) and the planar geometry of a tag on a table.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace unop {

struct CameraModel {
  std::string camera;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // OpenCV pixel convention (pixel centres at integers)
  std::vector<double> distortion;         // k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]; may be empty
  cv::Matx44d table_from_camera = cv::Matx44d::eye();  // camera pose in the table frame
  double table_height_m = 0.0;

  cv::Matx33d K() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }
  cv::Matx33d R() const;  // rotation table <- camera
  cv::Vec3d t() const;    // camera centre in the table frame
};

// Empty string when the model is usable, else a short reason ("fx must be > 0", ...).
std::string validate_camera(const CameraModel& cam);

// Parse a CameraInfo JSON message and validate it. Returns "" on success, else the reason
// (the message is then unusable). expected_camera may be empty (no check).
std::string parse_camera_info(const std::string& json_text, const std::string& expected_camera, CameraModel& out);

// Pixel (OpenCV convention) -> normalised image coordinates (x/z, y/z), undistorted when the model
// has distortion coefficients.
std::vector<cv::Point2d> normalize_pixels(const CameraModel& cam, const std::vector<cv::Point2d>& px);

// Intersect the camera ray through a normalised image point with the plane z = plane_z (table frame).
// False when the ray is parallel to the plane or the plane lies behind the camera.
bool intersect_plane(const CameraModel& cam, const cv::Point2d& normalized, double plane_z, cv::Vec3d& out);

struct Planar {
  double x = 0, y = 0, theta = 0;
};

// Planar pose (table frame) of a tag whose plane is z = plane_z, from its four corners in pixels
// in libapriltag's order (OpenCV pixel convention already applied):
//   p0 = (-s/2, +s/2), p1 = (+s/2, +s/2), p2 = (+s/2, -s/2), p3 = (-s/2, -s/2) in the tag frame
//   (x right, y down on the printed tag viewed upright, z into the tag).
// Position: the ray through the tag centre (intersection of the diagonals of the undistorted corners,
// a projective invariant) meets the plane. Yaw: direction of the tag's +x axis on the plane, from the
// four corners back-projected onto the plane. Returns "" or a reason.
std::string planar_tag_pose(const CameraModel& cam, const std::array<cv::Point2d, 4>& corners_px, double plane_z,
                            Planar& out);

// SE(2) helpers
double wrap_angle(double a);
Planar compose(const Planar& a, const Planar& b);  // a * b
Planar inverse(const Planar& a);

}  // namespace unop
