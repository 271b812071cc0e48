// dichflow::tfrog::Client's commands and queries: velocity (latest wins), stop, free wheels, freeze, poses.
#include <cmath>

#include "client_shared.hpp"

namespace dichflow::tfrog {

SendResult Client::send(double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w)) throw ConfigError("tfrog send: v and w must be finite");
  Shared& s = *shared_;
  SendResult r;
  bool report_drop = false;
  {
    std::lock_guard lk(s.m);
    if (s.state != State::Connected) {
      ++s.st.commands_dropped;
      report_drop = !s.drop_reported;
      s.drop_reported = true;
    } else {
      const double cv = std::clamp(v, -s.st.applied.v, s.st.applied.v);
      const double cw = std::clamp(w, -s.st.applied.w, s.st.applied.w);
      r = SendResult{true, cv != v || cw != w, cv, cw};
      if (s.pending_vel) ++s.st.commands_replaced;
      s.pending_vel = std::make_pair(cv, cw);
      s.last_command = clock::now();
      s.watchdog_armed = true;
    }
  }
  if (r.accepted) {
    s.cv_work.notify_one();
  } else if (report_drop) {
    s.emit(EventKind::Dropped, "send() while " + to_string(state()) + ": command dropped");
  }
  return r;
}

bool Client::stop_robot() noexcept {
  Shared& s = *shared_;
  try {
    {
      std::lock_guard lk(s.m);
      if (s.state != State::Connected) return false;
      s.pending_vel.reset();
      s.watchdog_armed = false;
    }
    Shared* raw = shared_.get();
    return s.call_sync<bool>("stop_robot", 2, true, false, [raw] { return raw->stop_now(); });
  } catch (...) {
    return false;
  }
}

void Client::free_wheels() {
  Shared* raw = shared_.get();
  const bool ok = shared_->call_sync<bool>("YPSpur_free", 1, false, false, [raw] {
    return raw->checked("YPSpur_free", [raw] { return raw->api.free_wheels(); }).has_value();
  });
  if (!ok) throw CommandError("YPSpur_free failed: " + status().last_error);
}

void Client::freeze() {
  Shared* raw = shared_.get();
  const bool ok = shared_->call_sync<bool>("YPSpur_freeze", 1, false, false, [raw] {
    return raw->checked("YPSpur_freeze", [raw] { return raw->api.freeze(); }).has_value();
  });
  if (!ok) throw CommandError("YPSpur_freeze failed: " + status().last_error);
}

void Client::unfreeze() {
  Shared* raw = shared_.get();
  // Freeze stores commands and applies them on unfreeze: overwrite whatever is stored with (0, 0) first.
  const bool ok = shared_->call_sync<bool>("YPSpur_unfreeze", 2, false, false, [raw] {
    return raw->checked("YPSpur_vel", [raw] { return raw->api.vel(0.0, 0.0); }).has_value() &&
           raw->checked("YPSpur_unfreeze", [raw] { return raw->api.unfreeze(); }).has_value();
  });
  if (!ok) throw CommandError("YPSpur_unfreeze failed: " + status().last_error);
}

Pose Client::pose(Frame frame) {
  Shared* raw = shared_.get();
  const int cs = static_cast<int>(frame);
  return shared_->call_sync<Pose>("YPSpur_get_pos", 1, false, false, [raw, cs] {
    Pose p;
    const auto t = raw->checked("YPSpur_get_pos", [&] { return raw->api.get_pos(cs, &p.x, &p.y, &p.theta); });
    if (!t) throw CommandError(raw->last_error());
    p.stamp = *t;
    return p;
  });
}

Velocity Client::velocity() {
  Shared* raw = shared_.get();
  return shared_->call_sync<Velocity>("YPSpur_get_vel", 1, false, false, [raw] {
    Velocity v;
    const auto t = raw->checked("YPSpur_get_vel", [&] { return raw->api.get_vel(&v.v, &v.w); });
    if (!t) throw CommandError(raw->last_error());
    v.stamp = *t;
    return v;
  });
}

void Client::set_pose(Frame frame, double x, double y, double theta) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(theta))
    throw ConfigError("tfrog set_pose: values must be finite");
  Shared* raw = shared_.get();
  const int cs = static_cast<int>(frame);
  const bool ok = shared_->call_sync<bool>("YPSpur_set_pos", 1, false, false, [=] {
    return raw->checked("YPSpur_set_pos", [=] { return raw->api.set_pos(cs, x, y, theta); }).has_value();
  });
  if (!ok) throw CommandError("YPSpur_set_pos failed: " + status().last_error);
}

}  // namespace dichflow::tfrog
