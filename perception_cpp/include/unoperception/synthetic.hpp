// Synthetic camera images of AprilTags on a table: exact projective rendering with area sampling
// (used by the ctest suite and by `uno-perception --bench`).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "unoperception/camera.hpp"

namespace unop {

struct SceneTag {
  int id = 0;
  double size_m = 0.05;      // black border edge
  double x = 0, y = 0, z = 0;  // tag centre in the table frame (z = tag plane)
  double yaw = 0;            // tag +x axis in the table frame; the tag faces up
};

struct RenderOptions {
  std::string family = "tag36h11";
  int supersample = 4;       // samples per pixel along each axis
  int background = 150;      // table grey
  int white = 255, black = 0;
  double noise_sigma = 0.0;  // additive Gaussian noise (grey levels)
  unsigned seed = 1;
};

// Grey image (CV_8UC1) of the tags seen by cam (distortion honoured).
cv::Mat render_scene(const CameraModel& cam, const std::vector<SceneTag>& tags, const RenderOptions& opt = {});

// A camera h metres above the table origin looking down (image x ~ table +x, image y ~ table -y),
// then tilted by roll/pitch (radians, about the table x and y axes).
CameraModel top_camera(int width, int height, double f_px, double height_m, double tilt_x = 0, double tilt_y = 0);

// Project a table-frame point to pixels (with distortion).
cv::Point2d project(const CameraModel& cam, const cv::Vec3d& p_table);

}  // namespace unop
