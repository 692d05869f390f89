// Tag configuration (deploy/tags.json): which tag ids sit on which object, and where.
#pragma once

#include <string>
#include <vector>

#include "unoperception/camera.hpp"

namespace unop {

struct TagSpec {
  int id = -1;
  std::string object;
  double size_m = 0.05;     // outer edge of the black border
  double height_m = 0.0;    // tag plane above the table surface
  double offset_x = 0.0;    // tag centre in the object frame
  double offset_y = 0.0;
  double yaw_rad = 0.0;     // tag +x axis in the object frame
  Planar object_from_tag() const { return {offset_x, offset_y, yaw_rad}; }
};

struct TagConfig {
  std::string family = "tag36h11";
  std::vector<TagSpec> tags;
  const TagSpec* find(int id) const;
};

// Parse the JSON text; returns "" or a reason.
std::string parse_tag_config(const std::string& json_text, TagConfig& out);
// Read and parse a file; returns "" or a reason.
std::string load_tag_config(const std::string& path, TagConfig& out);

}  // namespace unop
