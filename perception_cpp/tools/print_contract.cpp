// perception_contract: prints include/unoperception/contract.hpp as one JSON object, for
// tests/perception/test_contract_header.py to compare with service/unopush/protocol.py.
// Header only (contract.hpp + nlohmann), so the test can compile it without the rest of the build.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "unoperception/contract.hpp"

namespace c = unop::contract;
using Json = nlohmann::ordered_json;

namespace {

template <typename Names>
Json names(const Names& list) {
  Json out = Json::array();
  for (std::string_view n : list) out.push_back(std::string(n));
  return out;
}

template <typename Fields, typename Required>
Json message(const char* direction, const Fields& fields, const Required& required) {
  return Json{{"direction", direction}, {"fields", names(fields)}, {"required", names(required)}};
}

}  // namespace

int main() {
  Json keys = Json::object();
  for (const c::Key& k : c::kKeys) keys[std::string(k.keys_method)] = std::string(k.pattern);

  Json image = message("read", c::image_header::kFields, c::image_header::kRequired);
  image["values"] = {{c::image_header::kEncoding, names(c::image_header::kEncodings)}};
  image["maximum"] = {{c::image_header::kWidth, c::image_header::kMaxSide},
                      {c::image_header::kHeight, c::image_header::kMaxSide}};

  Json info = message("read", c::camera_info::kFields, c::camera_info::kRequired);
  info["maximum"] = {{c::camera_info::kWidth, c::camera_info::kMaxSide},
                     {c::camera_info::kHeight, c::camera_info::kMaxSide}};
  info["items"] = {{c::camera_info::kTableFromCamera, c::camera_info::kTableFromCameraSize}};

  Json pose = message("write", c::object_pose::kFields, c::object_pose::kRequired);
  pose["values"] = {{c::object_pose::kSource, Json::array({std::string(c::object_pose::kSourcePerception)})}};
  pose["nested"] = {{c::object_pose::kQuality, c::pose_quality::kModel}};

  Json messages = Json::object();
  messages[std::string(c::image_header::kModel)] = std::move(image);
  messages[std::string(c::camera_info::kModel)] = std::move(info);
  messages[std::string(c::object_pose::kModel)] = std::move(pose);
  messages[std::string(c::pose_quality::kModel)] =
      message("write", c::pose_quality::kFields, c::pose_quality::kRequired);
  messages[std::string(c::component_status::kModel)] =
      message("write", c::component_status::kFields, c::component_status::kRequired);

  Json out = {{"schema_version", c::kSchemaVersion},
              {"component", std::string(c::kComponent)},
              {"keys", std::move(keys)},
              {"messages", std::move(messages)}};
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
