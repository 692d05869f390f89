#include "zenoh_transport.hpp"

#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <pybind11/embed.h>
#include <pybind11/functional.h>

#include "unoperception/contract.hpp"

namespace py = pybind11;

namespace unop {

namespace {

// import zenoh after adding the ':'-separated site dirs (the venv's, compiled in) to sys.path
py::module_ import_zenoh(const std::string& paths) {
  py::module_ site = py::module_::import("site");
  std::stringstream ss(paths);
  std::string p;
  while (std::getline(ss, p, ':'))
    if (!p.empty()) site.attr("addsitedir")(p);
  try {
    return py::module_::import("zenoh");
  } catch (const py::error_already_set& e) {
    throw std::runtime_error(std::string("cannot import the eclipse-zenoh Python package (site dirs '") + paths +
                             "'; set UNOPUSH_PYTHONPATH or --pythonpath): " + e.what());
  }
}

py::list split_endpoints(const std::string& connect) {
  py::list out;
  std::stringstream ss(connect);
  std::string e;
  while (std::getline(ss, e, ',')) {
    e.erase(0, e.find_first_not_of(" \t"));
    e.erase(e.find_last_not_of(" \t") + 1);
    if (!e.empty()) out.append(e);
  }
  return out;
}

// The zenoh.Config of these options (see TransportOptions); std::runtime_error if Zenoh refuses it.
py::object make_config(const py::object& zenoh, const TransportOptions& opt) {
  py::module_ json = py::module_::import("json");
  py::object conf;
  const bool file = !opt.config_file.empty();
  try {
    conf = file ? zenoh.attr("Config").attr("from_file")(opt.config_file) : zenoh.attr("Config")();
  } catch (const py::error_already_set& e) {
    throw std::runtime_error("Zenoh config file " + opt.config_file + ": " + e.what());
  }
  auto ins = [&](const char* k, const std::string& v) {
    try {
      conf.attr("insert_json5")(k, v);
    } catch (const py::error_already_set& e) {
      throw std::runtime_error(std::string("Zenoh setting ") + k + ": " + e.what());
    }
  };
  auto quoted = [&](const std::string& v) { return py::str(json.attr("dumps")(v)).cast<std::string>(); };
  if (!opt.mode.empty()) {
    ins("mode", quoted(opt.mode));
  } else if (!file) {
    ins("mode", "\"client\"");
  }
  if (!file) {
    ins("scouting/multicast/enabled", "false");
    ins("transport/link/tx/lease", std::to_string(opt.link_lease_ms));
  }
  if (!opt.connect.empty() || (!file && opt.mode != "router")) {
    py::list endpoints = split_endpoints(opt.connect.empty() ? kDefaultEndpoint : opt.connect);
    ins("connect/endpoints", py::str(json.attr("dumps")(endpoints)).cast<std::string>());
  }
  if (!opt.listen.empty())
    ins("listen/endpoints", py::str(json.attr("dumps")(split_endpoints(opt.listen))).cast<std::string>());
  if (!opt.user.empty()) {
    ins("transport/auth/usrpwd/user", quoted(opt.user));
    ins("transport/auth/usrpwd/password", quoted(opt.password));
  }
  for (const std::string& item : opt.cfg) {  // as zenohd's --cfg: split at the first colon
    const auto colon = item.find(':');
    if (colon == std::string::npos || colon == 0)
      throw std::runtime_error("--cfg " + item + ": expected KEY:VALUE, e.g. 'scouting/multicast/enabled:false'");
    const std::string key = item.substr(0, colon);
    ins(key.c_str(), item.substr(colon + 1));
  }
  return conf;
}

}  // namespace

std::string ZenohTransport::check(const TransportOptions& opt) {
  py::scoped_interpreter interpreter(false);
  py::module_ zenoh = import_zenoh(opt.pythonpath);
  make_config(zenoh, opt);
  std::string who = opt.user.empty() ? std::string("no credentials of its own") : "user " + opt.user;
  return "connect " + opt.describe() + (opt.listen.empty() ? std::string() : ", listen " + opt.listen) +
         (opt.mode.empty() ? std::string() : ", mode " + opt.mode) + ", " + who +
         (opt.config_file.empty() ? std::string() : ", Zenoh config " + opt.config_file) +
         (opt.cfg.empty() ? std::string() : ", " + std::to_string(opt.cfg.size()) + " --cfg");
}

struct ZenohTransport::Impl {
  TransportOptions opt;
  TransportHandlers h;
  bool interpreter = false;
  bool closed = false;
  std::optional<py::gil_scoped_release> released;
  py::object zenoh, session, pose_pub, status_pub, sub_image, sub_info, queryable, token, json_encoding;
  std::string k_image, k_info, k_pose, k_status, k_alive;

  void start() {
    py::initialize_interpreter(false);  // no Python signal handlers: the C++ main owns SIGINT/SIGTERM
    interpreter = true;
    zenoh = import_zenoh(opt.pythonpath);
    py::object conf = make_config(zenoh, opt);
    try {
      session = zenoh.attr("open")(conf);
    } catch (const py::error_already_set& e) {
      throw std::runtime_error("cannot open a Zenoh session to " + opt.describe() + ": " + e.what());
    }
    k_image = contract::key_expr(opt.prefix, contract::kCameraImage, opt.camera);
    k_info = contract::key_expr(opt.prefix, contract::kCameraInfo, opt.camera);
    k_pose = contract::key_expr(opt.prefix, contract::kObjectPose, opt.camera);
    k_status = contract::key_expr(opt.prefix, contract::kStatus, opt.camera);
    k_alive = contract::key_expr(opt.prefix, contract::kAlive, opt.camera);
    json_encoding = zenoh.attr("Encoding").attr("APPLICATION_JSON");
    pose_pub = session.attr("declare_publisher")(k_pose, py::arg("encoding") = json_encoding);
    status_pub = session.attr("declare_publisher")(k_status, py::arg("encoding") = json_encoding);

    // Keep every callback short: it runs on a Zenoh thread holding the GIL.
    py::cpp_function frame_cb([this](py::object sample) {
      try {
        py::object payload = sample.attr("payload").attr("to_bytes")();
        char* data = nullptr;
        Py_ssize_t n = 0;
        if (PyBytes_AsStringAndSize(payload.ptr(), &data, &n) != 0) {
          PyErr_Clear();
          n = 0;
        }
        std::optional<std::string> att;
        py::object a = sample.attr("attachment");
        if (!a.is_none()) {
          try {
            att = a.attr("to_string")().cast<std::string>();
          } catch (const py::error_already_set&) {
            att.reset();  // not UTF-8
          }
        }
        if (h.on_frame) h.on_frame(reinterpret_cast<const uint8_t*>(data), static_cast<size_t>(n), att);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uno-perception: frame callback: %s\n", e.what());
      }
    });
    py::cpp_function info_cb([this](py::object sample) {
      try {
        std::string s = sample.attr("payload").attr("to_bytes")().cast<std::string>();
        if (h.on_info) h.on_info(s);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uno-perception: camera info callback: %s\n", e.what());
      }
    });
    py::cpp_function query_cb([this](py::object query) {
      try {
        std::string s = h.status ? h.status() : "{}";
        query.attr("reply")(k_status, py::bytes(s), py::arg("encoding") = json_encoding);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uno-perception: status query: %s\n", e.what());
      }
    });
    sub_image = session.attr("declare_subscriber")(k_image, frame_cb);
    sub_info = session.attr("declare_subscriber")(k_info, info_cb);
    queryable = session.attr("declare_queryable")(k_status, query_cb);
    token = session.attr("liveliness")().attr("declare_token")(k_alive);
    released.emplace();  // from here on the main thread runs without the GIL
  }

  void shutdown() {
    if (closed || !interpreter) return;
    closed = true;
    released.reset();  // re-acquire on the main thread
    auto undeclare = [](py::object& o) {
      if (!o || o.is_none()) return;
      try {
        o.attr("undeclare")();
      } catch (const py::error_already_set&) {
      }
      o = py::object();
    };
    undeclare(token);
    undeclare(queryable);
    undeclare(sub_image);
    undeclare(sub_info);
    undeclare(pose_pub);
    undeclare(status_pub);
    if (session) {
      try {
        session.attr("close")();
      } catch (const py::error_already_set&) {
      }
    }
    session = py::object();
    json_encoding = py::object();
    zenoh = py::object();
    py::finalize_interpreter();
    interpreter = false;
  }
};

ZenohTransport::ZenohTransport(const TransportOptions& opt, TransportHandlers handlers) : impl_(new Impl) {
  impl_->opt = opt;
  impl_->h = std::move(handlers);
  try {
    impl_->start();
  } catch (const py::error_already_set& e) {
    std::string what = e.what();
    impl_->shutdown();
    throw std::runtime_error(what);
  } catch (...) {
    impl_->shutdown();
    throw;
  }
}

ZenohTransport::~ZenohTransport() { close(); }

void ZenohTransport::close() {
  if (impl_) impl_->shutdown();
}

void ZenohTransport::publish_pose(const std::string& json) {
  if (impl_->closed) return;
  py::gil_scoped_acquire gil;
  try {
    impl_->pose_pub.attr("put")(py::bytes(json));
  } catch (const py::error_already_set& e) {
    std::fprintf(stderr, "uno-perception: publish pose: %s\n", e.what());
  }
}

void ZenohTransport::publish_status(const std::string& json) {
  if (impl_->closed) return;
  py::gil_scoped_acquire gil;
  try {
    impl_->status_pub.attr("put")(py::bytes(json));
  } catch (const py::error_already_set& e) {
    std::fprintf(stderr, "uno-perception: publish status: %s\n", e.what());
  }
}

void ZenohTransport::query_info() {
  if (impl_->closed) return;
  py::gil_scoped_acquire gil;
  try {
    Impl* self = impl_.get();
    py::cpp_function reply_cb([self](py::object reply) {
      try {
        py::object ok = reply.attr("ok");
        if (ok.is_none()) return;
        std::string s = ok.attr("payload").attr("to_bytes")().cast<std::string>();
        if (self->h.on_info) self->h.on_info(s);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "uno-perception: camera info reply: %s\n", e.what());
      }
    });
    impl_->session.attr("get")(impl_->k_info, reply_cb, py::arg("timeout") = 1.0);
  } catch (const py::error_already_set& e) {
    std::fprintf(stderr, "uno-perception: camera info query: %s\n", e.what());
  }
}

}  // namespace unop
