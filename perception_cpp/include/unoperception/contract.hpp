// The part of the UNO Push Zenoh contract that uno-perception speaks, mirrored by hand from
// service/unopush/protocol.py (its Keys class and pydantic messages). Every key expression and every
// message field name the sidecar reads or writes comes from here.
//
// tests/perception/test_contract_header.py compiles tools/print_contract.cpp (which prints these
// constants as JSON) and compares them with Keys and Model.model_json_schema(): rename a field on
// either side and that test fails, so change both sides together.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

namespace unop::contract {

inline constexpr int kSchemaVersion = 1;                       // protocol.SCHEMA_VERSION
inline constexpr std::string_view kComponent = "perception";  // this process in status/{component}, alive/{component}

// A key expression relative to the prefix; {camera} and {component} are placeholders. `keys_method`
// is the protocol.Keys member that builds the same key.
struct Key {
  std::string_view keys_method;
  std::string_view pattern;
};

inline constexpr Key kCameraImage{"camera_image", "camera/{camera}/image"};  // subscribed: raw frames
inline constexpr Key kCameraInfo{"camera_info", "camera/{camera}/info"};     // subscribed and queried
inline constexpr Key kObjectPose{"object_pose", "object/pose"};              // published
inline constexpr Key kStatus{"status", "status/{component}"};                // published and queryable
inline constexpr Key kAlive{"alive", "alive/{component}"};                   // liveliness token
inline constexpr std::array kKeys = {kCameraImage, kCameraInfo, kObjectPose, kStatus, kAlive};

// The full key: prefix (trailing '/' dropped, as Keys does) + "/" + the pattern with {camera} and
// {component} (= kComponent) filled in.
inline std::string key_expr(std::string_view prefix, const Key& key, std::string_view camera) {
  std::string suffix(key.pattern);
  for (auto [placeholder, value] : {std::pair<std::string_view, std::string_view>{"{camera}", camera},
                                    {"{component}", kComponent}})
    if (auto at = suffix.find(placeholder); at != std::string::npos) suffix.replace(at, placeholder.size(), value);
  while (!prefix.empty() && prefix.back() == '/') prefix.remove_suffix(1);
  return std::string(prefix) + "/" + suffix;
}

// Messages. kFields: every field of the model (JSON names, "schema" included); kRequired: the fields
// without a default in the pydantic model. Readers require "schema" == kSchemaVersion as well, like
// protocol.decode().

// ImageHeader: the attachment of a raw frame on camera/{camera}/image (read).
namespace image_header {
inline constexpr std::string_view kModel = "ImageHeader";
inline constexpr std::string_view kSchema = "schema";
inline constexpr std::string_view kCamera = "camera";
inline constexpr std::string_view kSeq = "seq";
inline constexpr std::string_view kStampS = "stamp_s";
inline constexpr std::string_view kPublishWallS = "publish_wall_s";
inline constexpr std::string_view kWidth = "width";
inline constexpr std::string_view kHeight = "height";
inline constexpr std::string_view kEncoding = "encoding";
inline constexpr std::string_view kStep = "step";
inline constexpr std::array kFields = {kSchema, kCamera, kSeq,      kStampS, kPublishWallS,
                                       kWidth,  kHeight, kEncoding, kStep};
inline constexpr std::array kRequired = {kCamera, kSeq, kStampS, kPublishWallS, kWidth, kHeight, kEncoding, kStep};
inline constexpr std::string_view kMono8 = "mono8";
inline constexpr std::string_view kRgb8 = "rgb8";
inline constexpr std::array kEncodings = {kMono8, kRgb8};
inline constexpr int kMaxSide = 8192;  // width and height
}  // namespace image_header

// CameraInfo on camera/{camera}/info (read).
namespace camera_info {
inline constexpr std::string_view kModel = "CameraInfo";
inline constexpr std::string_view kSchema = "schema";
inline constexpr std::string_view kCamera = "camera";
inline constexpr std::string_view kWidth = "width";
inline constexpr std::string_view kHeight = "height";
inline constexpr std::string_view kFx = "fx";
inline constexpr std::string_view kFy = "fy";
inline constexpr std::string_view kCx = "cx";
inline constexpr std::string_view kCy = "cy";
inline constexpr std::string_view kDistortion = "distortion";
inline constexpr std::string_view kTableFromCamera = "table_from_camera";
inline constexpr std::string_view kTableHeightM = "table_height_m";
inline constexpr std::array kFields = {kSchema, kCamera, kWidth,      kHeight,          kFx,          kFy,
                                       kCx,     kCy,     kDistortion, kTableFromCamera, kTableHeightM};
inline constexpr std::array kRequired = {kCamera, kWidth, kHeight, kFx, kFy, kCx, kCy, kTableFromCamera};
inline constexpr int kMaxSide = 8192;               // width and height
inline constexpr size_t kTableFromCameraSize = 16;  // row-major 4x4
}  // namespace camera_info

// PoseQuality: the "quality" object inside ObjectPose (written).
namespace pose_quality {
inline constexpr std::string_view kModel = "PoseQuality";
inline constexpr std::string_view kOk = "ok";
inline constexpr std::string_view kReason = "reason";
inline constexpr std::string_view kDecisionMargin = "decision_margin";
inline constexpr std::array kFields = {kOk, kReason, kDecisionMargin};
inline constexpr std::array kRequired = {kOk};
}  // namespace pose_quality

// ObjectPose on object/pose (written).
namespace object_pose {
inline constexpr std::string_view kModel = "ObjectPose";
inline constexpr std::string_view kSchema = "schema";
inline constexpr std::string_view kSeq = "seq";
inline constexpr std::string_view kStampS = "stamp_s";
inline constexpr std::string_view kPublishWallS = "publish_wall_s";
inline constexpr std::string_view kX = "x";
inline constexpr std::string_view kY = "y";
inline constexpr std::string_view kTheta = "theta";
inline constexpr std::string_view kTagId = "tag_id";
inline constexpr std::string_view kObject = "object";
inline constexpr std::string_view kSource = "source";
inline constexpr std::string_view kQuality = "quality";  // a pose_quality object
inline constexpr std::array kFields = {kSchema, kSeq,   kStampS, kPublishWallS, kX,       kY,
                                       kTheta,  kTagId, kObject, kSource,       kQuality};
inline constexpr std::array kRequired = {kStampS, kPublishWallS, kX, kY, kTheta, kSource};
inline constexpr std::string_view kSourcePerception = "perception";  // the value of "source" this sidecar writes
}  // namespace object_pose

// ComponentStatus on status/{component} (written; also the reply to a query there). The keys inside
// counters, timing and detail are the sidecar's own (docs/perception.md), not part of protocol.py.
namespace component_status {
inline constexpr std::string_view kModel = "ComponentStatus";
inline constexpr std::string_view kSchema = "schema";
inline constexpr std::string_view kComponent = "component";
inline constexpr std::string_view kState = "state";
inline constexpr std::string_view kVersion = "version";
inline constexpr std::string_view kPid = "pid";
inline constexpr std::string_view kUptimeS = "uptime_s";
inline constexpr std::string_view kCounters = "counters";
inline constexpr std::string_view kTiming = "timing";
inline constexpr std::string_view kDetail = "detail";
// the typed capabilities of a robot endpoint (EndpointInfo); optional, never written by the sidecar
inline constexpr std::string_view kEndpoint = "endpoint";
inline constexpr std::array kFields = {kSchema,  kComponent, kState,  kVersion, kPid,
                                       kUptimeS, kCounters,  kTiming, kDetail, kEndpoint};
inline constexpr std::array kRequired = {kComponent, kState, kVersion, kPid, kUptimeS};
}  // namespace component_status

}  // namespace unop::contract
