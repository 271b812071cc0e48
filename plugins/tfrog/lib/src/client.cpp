// dichflow::tfrog::Client's life cycle: options, construction and shutdown (a worker stuck in libypspur is
// detached, never joined), connecting (limits from the robot's parameters, the dead-man supervisor), state.
#include <cmath>

#include "client_shared.hpp"

namespace dichflow::tfrog {

std::string to_string(State s) {
  switch (s) {
    case State::Disconnected: return "disconnected";
    case State::Connected: return "connected";
    case State::Lost: return "lost";
    case State::Failed: return "failed";
  }
  return "unknown";
}

std::string to_string(EventKind k) {
  switch (k) {
    case EventKind::Connected: return "connected";
    case EventKind::WatchdogStop: return "watchdog_stop";
    case EventKind::CommandFailed: return "command_failed";
    case EventKind::Reinitialised: return "reinitialised";
    case EventKind::Failed: return "failed";
    case EventKind::ConnectionLost: return "connection_lost";
    case EventKind::Dropped: return "dropped";
  }
  return "unknown";
}

namespace {

void validate(const ClientOptions& o) {
  const Limits& l = o.user_limits;
  for (double x : {l.v, l.w, l.acc_v, l.acc_w})
    if (!(x > 0.0) || !std::isfinite(x))
      throw ConfigError("tfrog user limits (v, w, acc_v, acc_w) must be positive finite numbers");
  if (o.call_timeout.count() <= 0) throw ConfigError("tfrog call_timeout must be > 0 ms");
  if (o.command_timeout.count() <= 0) throw ConfigError("tfrog command_timeout must be > 0 ms");
  if (o.heartbeat_period.count() < 0) throw ConfigError("tfrog heartbeat_period must be >= 0 ms (0 = off)");
}

}  // namespace

Client::Client(ClientOptions options) : shared_(std::make_shared<Shared>()) {
  validate(options);
  shared_->opts = std::move(options);
  detail::load_ypspur(shared_->api, shared_->opts.library_path);
  shared_->worker = std::thread(worker_main, shared_);
  shared_->watchdog = std::thread(watchdog_main, shared_);
}

Client::~Client() {
  Shared& s = *shared_;
  if (s.opts.stop_on_destroy && state() == State::Connected) stop_robot();
  {
    std::lock_guard lk(s.m);
    s.quit = true;
  }
  s.cv_work.notify_all();
  s.cv_watchdog.notify_all();
  s.watchdog.join();  // the watchdog never calls into libypspur, so it always finishes

  bool exited;
  {
    std::unique_lock lk(s.m);
    exited = s.cv_exit.wait_for(lk, s.opts.call_timeout, [&] { return s.worker_exited; });
    if (!exited) {
      // Stuck inside libypspur (stale queue): joining would hang for ever. The worker keeps its own
      // reference to Shared (and so to the library handle), so detaching leaves nothing dangling.
      s.abandoned = true;
      s.abandoned_flag.store(true);
      g_stuck_workers.fetch_add(1);
    }
  }
  {
    std::lock_guard lk(s.cb_m);
    s.cb = nullptr;  // the user's callback may reference objects that die with this Client
  }
  if (exited)
    s.worker.join();
  else
    s.worker.detach();
  // The robot was stopped above (or cannot be reached any more): tell the supervisor this is a clean close.
  s.supervisor.close_clean();
  if (s.holds_process_slot) g_connected.store(false);
}

void Client::connect(int msq_key) {
  Shared& s = *shared_;
  {
    std::lock_guard lk(s.m);
    if (s.state == State::Connected) throw ConnectError("already connected");
    if (s.state == State::Failed) s.state = State::Disconnected;  // a fresh attempt after a failure
    if (s.state == State::Lost)
      throw ConnectionLost("connect: connection lost earlier (" + s.st.last_error +
                           "); restart ypspur-coordinator and create a new client");
    if (!s.holds_process_slot) {
      if (g_connected.exchange(true))
        throw ConnectError(
            "another dichflow::tfrog::Client is connected in this process; libypspur has one connection "
            "per process");
      s.holds_process_slot = true;
    }
    s.msq_key = msq_key;
  }
  const Limits user = s.opts.user_limits;
  Shared* raw = shared_.get();
  auto body = [raw, msq_key, user]() -> std::pair<Limits, Limits> {
    Shared& w = *raw;
    if (w.timed("YPSpur_initex", [&] { return w.api.initex(msq_key); }) < 0)
      throw ConnectError(
          "no ypspur-coordinator answers on message-queue key " + key_hex(msq_key) +
          ": start `ypspur-coordinator -p ROBOT.param` (or --without-device for a test)" +
          (msq_key == kDefaultMsqKey
               ? std::string()
               : " with --msq-key " + std::to_string(msq_key) + " (the coordinator takes it in decimal)"));
    Limits maxima;
    const std::pair<int, double*> params[] = {{detail::kParamMaxVel, &maxima.v},
                                              {detail::kParamMaxW, &maxima.w},
                                              {detail::kParamMaxAccV, &maxima.acc_v},
                                              {detail::kParamMaxAccW, &maxima.acc_w}};
    const char* names[] = {"MAX_VEL", "MAX_W", "MAX_ACC_V", "MAX_ACC_W"};
    for (int i = 0; i < 4; ++i) {
      double value = std::nan("");
      if (w.timed("YP_get_parameter", [&] { return w.api.get_parameter(params[i].first, &value); }) < 0)
        throw ConnectError(std::string("YP_get_parameter(") + names[i] + ") failed on key " +
                           key_hex(msq_key));
      if (!(value > 0.0) || !std::isfinite(value))
        throw ConnectError(std::string("robot parameter ") + names[i] + " is " + std::to_string(value) +
                           ": the robot would not move; check the robot's .param file");
      *params[i].second = value;
    }
    // Limits start at zero on a fresh coordinator: YPSpur_vel does nothing until all four are set.
    const Limits applied{std::min(maxima.v, user.v), std::min(maxima.w, user.w),
                         std::min(maxima.acc_v, user.acc_v), std::min(maxima.acc_w, user.acc_w)};
    if (!w.set_limits(applied)) throw ConnectError("setting the velocity/acceleration limits failed");
    // A previous client may have left a command in force (the coordinator has no watchdog).
    if (w.timed("YPSpur_vel", [&] { return w.api.vel(0.0, 0.0); }) < 0)
      throw ConnectError("YPSpur_vel(0, 0) failed right after connecting");
    return {maxima, applied};
  };
  try {
    const auto [maxima, applied] =
        s.call_sync<std::pair<Limits, Limits>>("connect", 10, false, true, std::move(body));
    {
      std::lock_guard lk(s.m);
      s.st.robot_maxima = maxima;
      s.st.applied = applied;
      s.state = State::Connected;
      s.st.last_error.clear();
      s.last_command = clock::now();
      s.watchdog_armed = true;
      s.drop_reported = false;
    }
    if (s.supervisor.running() && s.supervisor.gone()) s.supervisor.close_clean();  // reap a dead one, start anew
    if (s.opts.supervisor && !s.supervisor.running()) {
      const std::string bin = detail::SupervisorLink::find_binary(s.opts.supervisor_path);
      if (!bin.empty()) {
        try {
          s.supervisor.start(bin, s.api.file, msq_key, s.opts.command_timeout, std::chrono::milliseconds(2000));
        } catch (...) {
          // Not connected without the dead-man switch that was asked for; the robot stands (vel(0, 0) above).
          std::lock_guard lk(s.m);
          s.state = State::Disconnected;
          s.watchdog_armed = false;
          throw;
        }
      }
    }
    s.emit(EventKind::Connected, "connected on key " + key_hex(msq_key) + " via " + s.api.file +
                                     (s.supervisor.running() ? " (dead-man supervisor pid " +
                                                                   std::to_string(s.supervisor.pid()) + ")"
                                                             : std::string(" (no dead-man supervisor)")));
  } catch (const ConnectionLost&) {
    throw;  // keep the process slot: the worker may still be inside libypspur
  } catch (...) {
    std::lock_guard lk(s.m);
    if (s.state != State::Lost) {
      s.state = State::Disconnected;
      g_connected.store(false);
      s.holds_process_slot = false;
    }
    throw;
  }
}

Status Client::status() const {
  std::lock_guard lk(shared_->m);
  Status s = shared_->st;
  s.state = shared_->state;
  s.stuck_workers_in_process = g_stuck_workers.load();
  s.supervisor_pid = shared_->supervisor.running() ? static_cast<int>(shared_->supervisor.pid()) : -1;
  return s;
}

State Client::state() const {
  std::lock_guard lk(shared_->m);
  return shared_->state;
}

void Client::set_event_callback(EventCallback cb) {
  std::lock_guard lk(shared_->cb_m);
  shared_->cb = std::move(cb);
}

const std::string& Client::library_file() const { return shared_->api.file; }

}  // namespace dichflow::tfrog
