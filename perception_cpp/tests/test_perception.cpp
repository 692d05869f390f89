// ctest suite of uno-perception's core (no Zenoh, no Python): `perception_unit <case>`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "unoperception/camera.hpp"
#include "unoperception/contract.hpp"
#include "unoperception/detector.hpp"
#include "unoperception/json.hpp"
#include "unoperception/pipeline.hpp"
#include "unoperception/synthetic.hpp"
#include "unoperception/tags.hpp"

using namespace unop;

static int failures = 0;
#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

static TagConfig one_tag(double size = 0.05, double height = 0.03) {
  TagConfig c;
  c.tags.push_back(TagSpec{0, "X", size, height, 0, 0, 0});
  return c;
}

static json::Json camera_message(const CameraModel& c) {
  json::Json T = json::Json::array(), D = json::Json::array();
  for (int i = 0; i < 16; ++i) T.push_back(c.table_from_camera.val[i]);
  for (double d : c.distortion) D.push_back(d);
  return {{"schema", 1},   {"camera", c.camera}, {"width", c.width},          {"height", c.height},
          {"fx", c.fx},    {"fy", c.fy},         {"cx", c.cx},                {"cy", c.cy},
          {"distortion", D}, {"table_from_camera", T}, {"table_height_m", c.table_height_m}};
}

static std::string camera_json(const CameraModel& c) { return json::dump(camera_message(c)); }

// Corner order and axis convention of libapriltag, and the +0.5 px correction.
static void corner_order() {
  CameraModel cam = top_camera(640, 480, 600, 0.6, 0.05, -0.08);
  for (double yaw : {0.3, 0.3 + M_PI / 2, -2.5}) {
    SceneTag st{0, 0.05, 0.01, -0.02, 0.03, yaw};
    RenderOptions ro;
    ro.noise_sigma = 1.5;
    cv::Mat img = render_scene(cam, {st}, ro);
    Detector det({});
    auto ds = det.detect(img);
    CHECK(ds.size() == 1);
    if (ds.empty()) return;
    const double h = 0.025;
    // expected: p0=(-h,+h) p1=(+h,+h) p2=(+h,-h) p3=(-h,-h) in the tag frame (x right, y down on the print)
    const double tag_xy[4][2] = {{-h, +h}, {+h, +h}, {+h, -h}, {-h, -h}};
    const cv::Vec3d xa(std::cos(yaw), std::sin(yaw), 0), ya(std::sin(yaw), -std::cos(yaw), 0), c(st.x, st.y, st.z);
    double worst = 0;
    for (int k = 0; k < 4; ++k) {
      cv::Point2d e = project(cam, c + tag_xy[k][0] * xa + tag_xy[k][1] * ya);
      worst = std::max(worst, cv::norm(e - ds[0].corners[k]));
    }
    cv::Point2d ce = project(cam, c);
    std::printf("yaw %.2f: worst corner error %.3f px, centre error %.3f px, margin %.1f\n", yaw, worst,
                cv::norm(ce - ds[0].centre), ds[0].decision_margin);
    // a wrong order or a missing +0.5 px correction shows up as >= 0.5 px; single detections scatter
    // by up to ~0.2 px (the accuracy cases bound the statistics)
    CHECK(worst < 0.3);
    CHECK(cv::norm(ce - ds[0].centre) < 0.2);
  }
  // and at yaw 0 (tag upright in the image): p0 bottom-left, p1 bottom-right, p2 top-right, p3 top-left
  CameraModel straight = top_camera(640, 480, 600, 0.6);
  Detector det({});
  auto ds = det.detect(render_scene(straight, {SceneTag{0, 0.05, 0, 0, 0.03, 0}}, {}));
  CHECK(ds.size() == 1);
  if (ds.empty()) return;
  const auto& p = ds[0].corners;
  CHECK(p[0].x < p[1].x && p[0].y > p[3].y && p[2].x > p[3].x && p[1].y > p[2].y);
}

static int accuracy(bool distorted, int n, double pos_tol_mm, double yaw_tol_deg, double decimate) {
  std::mt19937 rng(distorted ? 7 : 3);
  std::uniform_real_distribution<double> U(0, 1);
  std::vector<double> pe, ye;
  int missed = 0;
  PipelineParams pp;
  pp.roi = false;
  pp.detector.decimate = decimate;
  pp.gate.max_jump_m = 10;  // random poses: no jump gate here
  pp.gate.max_jump_rad = 10;
  Pipeline pipe(pp, one_tag());
  double stamp = 0;
  for (int i = 0; i < n; ++i) {
    CameraModel cam = top_camera(640, 480, 560 + 80 * U(rng), 0.55 + 0.15 * U(rng), (U(rng) - 0.5) * 0.5,
                                 (U(rng) - 0.5) * 0.5);
    cam.cx += (U(rng) - 0.5) * 10;
    cam.cy += (U(rng) - 0.5) * 10;
    if (distorted) cam.distortion = {-0.12 - 0.1 * U(rng), 0.05, 0.001 * (U(rng) - 0.5), 0.001 * (U(rng) - 0.5), 0.0};
    pipe.set_camera(cam);
    // tag centre under a random pixel, random yaw
    cv::Point2d px(90 + U(rng) * 460, 90 + U(rng) * 300);
    cv::Vec3d X;
    intersect_plane(cam, normalize_pixels(cam, {px})[0], 0.03, X);
    SceneTag st{0, 0.05, X[0], X[1], 0.03, (U(rng) * 2 - 1) * M_PI};
    RenderOptions ro;
    ro.noise_sigma = 1.5;
    ro.seed = i + 1;
    cv::Mat img = render_scene(cam, {st}, ro);
    FrameResult r = pipe.process_grey(img, stamp += 1.0);
    if (r.poses.empty() || !r.poses[0].valid) {
      ++missed;
      continue;
    }
    const PoseResult& p = r.poses[0];
    pe.push_back(1000 * std::hypot(p.pose.x - st.x, p.pose.y - st.y));
    ye.push_back(std::abs(wrap_angle(p.pose.theta - st.yaw)) * 180 / M_PI);
    CHECK(p.ok);
  }
  double mp = median(pe), my = median(ye);
  double xp = pe.empty() ? 0 : *std::max_element(pe.begin(), pe.end());
  double xy = ye.empty() ? 0 : *std::max_element(ye.begin(), ye.end());
  std::printf("%s decimate %.1f: %d poses, %d missed; position median %.3f mm max %.3f mm; yaw median %.3f deg max %.3f deg\n",
              distorted ? "distorted" : "pinhole", decimate, (int)pe.size(), missed, mp, xp, my, xy);
  CHECK(missed == 0);
  CHECK(mp <= pos_tol_mm);
  CHECK(my <= yaw_tol_deg);
  return 0;
}

static void synthetic_accuracy() {
  accuracy(false, 30, 0.2, 0.2, 2.0);
  accuracy(false, 15, 0.2, 0.2, 1.0);
}
static void synthetic_distortion() { accuracy(true, 12, 0.25, 0.25, 2.0); }

static void no_tag() {
  CameraModel cam = top_camera(640, 480, 600, 0.6);
  PipelineParams pp;
  Pipeline pipe(pp, one_tag());
  pipe.set_camera(cam);
  RenderOptions ro;
  ro.noise_sigma = 8;
  cv::Mat blank = render_scene(cam, {}, ro);
  CHECK(pipe.process_grey(blank, 1).detections == 0);
  cv::Mat noise(480, 640, CV_8UC1);
  cv::RNG(5).fill(noise, cv::RNG::UNIFORM, 0, 256);
  CHECK(pipe.process_grey(noise, 2).detections == 0);
  cv::Mat grad(480, 640, CV_8UC1);
  for (int r = 0; r < 480; ++r)
    for (int c = 0; c < 640; ++c) grad.at<uint8_t>(r, c) = static_cast<uint8_t>((c / 40 + r / 40) % 2 ? 230 : 20);
  auto r = pipe.process_grey(grad, 3);  // checkerboard: quads but no valid code
  CHECK(r.detections == 0);
  CHECK(r.poses.empty());
  // a tag id that is not configured gives no pose
  cv::Mat other = render_scene(cam, {SceneTag{5, 0.05, 0, 0, 0.03, 0}}, {});
  auto o = pipe.process_grey(other, 4);
  CHECK(o.detections == 1);
  CHECK(o.unknown_ids == 1);
  CHECK(o.poses.empty());
}

static void camera_info_rejected() {
  CameraModel good = top_camera(640, 480, 600, 0.6);
  CameraModel out;
  CHECK(parse_camera_info(camera_json(good), "top", out).empty());
  auto bad = [&](std::function<void(CameraModel&)> f, const char* what) {
    CameraModel c = good;
    f(c);
    std::string r = parse_camera_info(camera_json(c), "top", out);
    std::printf("%-24s -> %s\n", what, r.c_str());
    CHECK(!r.empty());
  };
  bad([](CameraModel& c) { c.fx = 0; }, "fx = 0");
  bad([](CameraModel& c) { c.fy = -5; }, "fy < 0");
  bad([](CameraModel& c) { c.camera = "side"; }, "other camera");
  bad([](CameraModel& c) { c.distortion = {0.1, 0.2, 0.3}; }, "3 distortion coeffs");
  bad([](CameraModel& c) { c.table_from_camera(0, 0) = 2; }, "not a rotation");
  bad([](CameraModel& c) { c.table_from_camera(3, 3) = 0; }, "bad last row");
  CHECK(!parse_camera_info("{\"schema\":1,\"camera\":\"top\",\"fx\":NaN}", "top", out).empty());
  CHECK(!parse_camera_info("{\"schema\":2}", "top", out).empty());
  CHECK(!parse_camera_info("", "top", out).empty());
  CHECK(!parse_camera_info("[1,2]", "top", out).empty());
  std::string nofx = camera_json(good);
  nofx.replace(nofx.find("\"fx\""), 4, "\"fq\"");
  CHECK(!parse_camera_info(nofx, "top", out).empty());
  // size mismatch against frames: no poses, a reason
  PipelineParams pp;
  Pipeline pipe(pp, one_tag());
  cv::Mat img = render_scene(good, {SceneTag{0, 0.05, 0, 0, 0.03, 0}}, {});
  auto r0 = pipe.process_grey(img, 1);
  CHECK(r0.poses.empty());
  CHECK(!r0.skip_reason.empty());
  std::printf("no camera info: %s\n", r0.skip_reason.c_str());
  CameraModel small = good;
  small.width = 320;
  small.height = 240;
  pipe.set_camera(small);
  auto r1 = pipe.process_grey(img, 2);
  CHECK(r1.poses.empty());
  std::printf("wrong size: %s\n", r1.skip_reason.c_str());
  CHECK(r1.skip_reason.find("320x240") != std::string::npos);
  CameraModel nan = good;
  nan.fx = std::nan("");
  pipe.set_camera(nan);
  CHECK(!pipe.camera_reason().empty());
  CHECK(pipe.process_grey(img, 3).poses.empty());
  pipe.set_camera(good);
  auto r2 = pipe.process_grey(img, 4);
  CHECK(r2.poses.size() == 1 && r2.poses[0].ok);
}

static void image_header() {
  FrameHeader h;
  std::string ok = R"({"schema":1,"camera":"top","seq":3,"stamp_s":1.5,"publish_wall_s":1700000000.25,"width":4,"height":2,"encoding":"mono8","step":4})";
  CHECK(parse_image_header(ok, 8, "top", h).empty());
  CHECK(h.seq == 3 && h.width == 4 && h.height == 2 && h.step == 4);
  CHECK(!parse_image_header(ok, 7, "top", h).empty());
  CHECK(!parse_image_header(ok, 0, "top", h).empty());
  CHECK(!parse_image_header("", 8, "top", h).empty());
  CHECK(!parse_image_header("garbage", 8, "top", h).empty());
  CHECK(!parse_image_header(ok, 8, "side", h).empty());
  std::string bgr = ok;
  bgr.replace(bgr.find("mono8"), 5, "bgr8");
  CHECK(!parse_image_header(bgr, 8, "top", h).empty());
  std::string rgb = R"({"schema":1,"camera":"top","seq":3,"stamp_s":1.5,"publish_wall_s":1.0,"width":4,"height":2,"encoding":"rgb8","step":12})";
  CHECK(parse_image_header(rgb, 24, "top", h).empty());
  std::string narrow = rgb;
  narrow.replace(narrow.find("\"step\":12"), 9, "\"step\":4");
  CHECK(!parse_image_header(narrow, 8, "top", h).empty());
  // rgb8 frames give the same pose as mono8
  CameraModel cam = top_camera(640, 480, 600, 0.6);
  cv::Mat grey = render_scene(cam, {SceneTag{0, 0.05, 0.01, 0.02, 0.03, 0.4}}, {});
  cv::Mat rgbm;
  cv::Mat ch[] = {grey, grey, grey};
  cv::merge(ch, 3, rgbm);
  PipelineParams pp;
  Pipeline pipe(pp, one_tag());
  pipe.set_camera(cam);
  FrameHeader hh;
  hh.width = 640, hh.height = 480, hh.encoding = "rgb8", hh.step = 640 * 3, hh.stamp_s = 1;
  auto r = pipe.process(hh, rgbm.data);
  CHECK(r.poses.size() == 1);
  if (!r.poses.empty()) CHECK(std::hypot(r.poses[0].pose.x - 0.01, r.poses[0].pose.y - 0.02) < 3e-4);
}

static void outlier_gate() {
  OutlierGate g;
  CHECK(g.check({0, 0, 0}, 0.00).empty());
  CHECK(g.check({0.005, 0, 0.05}, 0.05).empty());
  std::string r = g.check({0.1, 0, 0}, 0.10);  // 95 mm jump
  std::printf("jump: %s\n", r.c_str());
  CHECK(!r.empty());
  CHECK(g.check({0.006, 0, 0.05}, 0.15).empty());        // back near the reference
  CHECK(!g.check({0.006, 0, 0.05 + 0.5}, 0.20).empty());  // 28.6 deg in one frame
  // a real move (three consistent outliers) re-locks
  CHECK(!g.check({0.2, 0.2, 1}, 0.25).empty());
  CHECK(!g.check({0.201, 0.2, 1}, 0.30).empty());
  CHECK(g.check({0.202, 0.2, 1}, 0.35).empty());
  CHECK(g.check({0.203, 0.2, 1}, 0.40).empty());
  // after a gap in time anything goes
  CHECK(g.check({-0.3, 0.1, -2}, 2.0).empty());
  // margin gate in the pipeline
  CameraModel cam = top_camera(640, 480, 600, 0.6);
  PipelineParams pp;
  pp.min_margin = 1e6;
  Pipeline pipe(pp, one_tag());
  pipe.set_camera(cam);
  auto res = pipe.process_grey(render_scene(cam, {SceneTag{0, 0.05, 0, 0, 0.03, 0}}, {}), 1);
  CHECK(res.poses.size() == 1 && !res.poses[0].ok && res.poses[0].valid);
  if (!res.poses.empty()) std::printf("margin: %s\n", res.poses[0].reason.c_str());
}

static void tag_offset() {
  // object pose = tag pose * inverse(object_from_tag)
  CameraModel cam = top_camera(640, 480, 600, 0.6, 0.1, -0.05);
  TagConfig cfg;
  cfg.tags.push_back(TagSpec{3, "A", 0.04, 0.02, 0.01, -0.02, M_PI / 2});
  PipelineParams pp;
  Pipeline pipe(pp, cfg);
  pipe.set_camera(cam);
  Planar obj{0.03, -0.04, 0.7};
  Planar tag = compose(obj, cfg.tags[0].object_from_tag());
  auto r = pipe.process_grey(render_scene(cam, {SceneTag{3, 0.04, tag.x, tag.y, 0.02, tag.theta}}, {}), 1);
  CHECK(r.poses.size() == 1);
  if (r.poses.empty()) return;
  const auto& p = r.poses[0];
  std::printf("object: (%.5f, %.5f, %.4f) expected (%.5f, %.5f, %.4f)\n", p.pose.x, p.pose.y, p.pose.theta, obj.x, obj.y,
              obj.theta);
  CHECK(p.object == "A" && p.tag_id == 3);
  CHECK(std::hypot(p.pose.x - obj.x, p.pose.y - obj.y) < 3e-4);
  CHECK(std::abs(wrap_angle(p.pose.theta - obj.theta)) < 0.005);
  Planar a{0.1, 0.2, 0.3};
  Planar i = compose(a, inverse(a));
  CHECK(std::abs(i.x) < 1e-12 && std::abs(i.y) < 1e-12 && std::abs(i.theta) < 1e-12);
}

static void json_case() {
  auto v = json::parse(R"({"a":[1,2.5,-3e2],"b":"x\"y\u00e9","c":true,"d":null,"e":{}})");
  CHECK(json::find(v, "a")->size() == 3);
  CHECK((*json::find(v, "a"))[2].get<double>() == -300);
  CHECK((*json::find(v, "a"))[0].is_number_integer() && !(*json::find(v, "a"))[1].is_number_integer());
  CHECK(json::find(v, "b")->get<std::string>() == "x\"y\xc3\xa9");
  CHECK(json::find(v, "c")->get<bool>() && json::find(v, "d")->is_null() && json::find(v, "e")->is_object());
  CHECK(json::find(v, "zz") == nullptr && json::find(*json::find(v, "a"), "a") == nullptr);
  std::string deep(64, '['), too_deep(65, '[');  // a value at depth 64 is fine, at 65 it is not
  deep += "1" + std::string(64, ']');
  too_deep += "1" + std::string(65, ']');
  CHECK(json::parse(deep).is_array());
  for (std::string badj : {"", "{", "{\"a\":NaN}", "{\"a\":Infinity}", "{\"a\":-Infinity}", "[1,]", "{\"a\":1} x",
                           "1e999", "-1e999", "\"\\q\"", "\"\xff\"", too_deep.c_str()}) {
    std::string why;
    try {
      json::parse(badj);
    } catch (const json::JsonError& e) {
      why = e.what();
    }
    std::printf("%-12.12s -> %s\n", badj.c_str(), why.c_str());
    CHECK(why.rfind("invalid JSON", 0) == 0);
  }
  // never NaN/Inf on the wire, in nested values too; insertion order kept
  json::Json o;
  o["x"] = std::nan("");
  o["q"] = "a\"b\n";
  o["n"] = 5;
  o["in"] = {{"y", HUGE_VAL}, {"z", json::Json::array({-HUGE_VAL, 1.5})}};
  std::string s = json::dump(o);
  std::printf("%s\n", s.c_str());
  CHECK(s == "{\"x\":0.0,\"q\":\"a\\\"b\\n\",\"n\":5,\"in\":{\"y\":0.0,\"z\":[0.0,1.5]}}");
  CHECK(json::parse(json::dump({{"t", 1723456789.123456}})).at("t").get<double>() == 1723456789.123456);
  CHECK(json::dump({{"bad", "\xff"}}) == "{\"bad\":\"\xef\xbf\xbd\"}");  // invalid UTF-8 replaced, not thrown
}

// "schema" (protocol.decode insists on it) or one of the model's required fields
template <typename Required>
static bool required_field(std::string_view field, const Required& required) {
  return field == "schema" || std::find(required.begin(), required.end(), field) != required.end();
}

// The fields contract.hpp calls required are exactly the ones the readers refuse to go without.
static void contract_required() {
  namespace c = contract;
  CameraModel good = top_camera(640, 480, 600, 0.6);
  CameraModel cam;
  const json::Json info = camera_message(good);
  CHECK(info.size() == c::camera_info::kFields.size());
  for (std::string_view f : c::camera_info::kFields) {
    json::Json m = info;
    CHECK(m.erase(std::string(f)) == 1);
    std::string r = parse_camera_info(json::dump(m), "top", cam);
    std::printf("CameraInfo without %-18s -> %s\n", std::string(f).c_str(), r.empty() ? "accepted" : r.c_str());
    CHECK(r.empty() != required_field(f, c::camera_info::kRequired));
  }
  const json::Json header = {{"schema", 1}, {"camera", "top"}, {"seq", 3},  {"stamp_s", 1.5},       {"publish_wall_s", 2.5},
                             {"width", 4},  {"height", 2},     {"encoding", "mono8"}, {"step", 4}};
  FrameHeader h;
  CHECK(header.size() == c::image_header::kFields.size());
  CHECK(parse_image_header(json::dump(header), 8, "top", h).empty());
  for (std::string_view f : c::image_header::kFields) {
    json::Json m = header;
    CHECK(m.erase(std::string(f)) == 1);
    std::string r = parse_image_header(json::dump(m), 8, "top", h);
    std::printf("ImageHeader without %-14s -> %s\n", std::string(f).c_str(), r.empty() ? "accepted" : r.c_str());
    CHECK(r.empty() != required_field(f, c::image_header::kRequired));
  }
  for (std::string_view e : c::image_header::kEncodings) {
    json::Json m = header;
    m["encoding"] = e;
    m["step"] = e == c::image_header::kRgb8 ? 12 : 4;
    CHECK(parse_image_header(json::dump(m), e == c::image_header::kRgb8 ? 24 : 8, "top", h).empty());
  }
  CHECK(c::key_expr("uno/panda/", c::kCameraImage, "top") == "uno/panda/camera/top/image");
  CHECK(c::key_expr("uno/panda", c::kStatus, "top") == "uno/panda/status/perception");
}

static void tags_config() {
  TagConfig c;
  CHECK(parse_tag_config(R"({"schema":1,"family":"tag36h11","tags":[{"id":0,"object":"X","size_m":0.05,"height_m":0.03,"offset_xy_m":[0.01,0],"yaw_rad":0.5}]})", c).empty());
  CHECK(c.tags.size() == 1 && c.tags[0].offset_x == 0.01 && c.tags[0].yaw_rad == 0.5 && c.find(0) && !c.find(1));
  CHECK(!parse_tag_config(R"({"schema":1,"tags":[]})", c).empty());
  CHECK(!parse_tag_config(R"({"schema":1,"tags":[{"id":0,"object":"X","size_m":-1}]})", c).empty());
  CHECK(!parse_tag_config(R"({"schema":1,"tags":[{"id":0,"object":"X","size_m":0.05},{"id":0,"object":"Y","size_m":0.05}]})", c).empty());
  CHECK(!parse_tag_config(R"({"schema":1,"tags":[{"id":1.5,"object":"X","size_m":0.05}]})", c).empty());
  CHECK(!load_tag_config("/nonexistent/tags.json", c).empty());
  CHECK(family_supported("tag36h11") && !family_supported("tag99h1"));
}

int main(int argc, char** argv) {
  std::map<std::string, std::function<void()>> cases = {
      {"corner_order", corner_order},   {"synthetic_accuracy", synthetic_accuracy},
      {"synthetic_distortion", synthetic_distortion}, {"no_tag", no_tag},
      {"camera_info_rejected", camera_info_rejected}, {"image_header", image_header},
      {"outlier_gate", outlier_gate},   {"tag_offset", tag_offset},
      {"json", json_case},              {"tags_config", tags_config},
      {"contract_required", contract_required},
  };
  std::vector<std::string> run;
  for (int i = 1; i < argc; ++i) run.push_back(argv[i]);
  if (run.empty())
    for (auto& kv : cases) run.push_back(kv.first);
  for (const auto& name : run) {
    auto it = cases.find(name);
    if (it == cases.end()) {
      std::fprintf(stderr, "unknown case %s\n", name.c_str());
      return 2;
    }
    std::printf("== %s\n", name.c_str());
    it->second();
  }
  std::printf(failures ? "FAILED (%d)\n" : "OK\n", failures);
  return failures ? 1 : 0;
}
