#include "dichflow/tfrog/client.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <future>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "supervisor_link.hpp"
#include "ypspur_api.hpp"

namespace dichflow::tfrog {

namespace {

using clock = std::chrono::steady_clock;

// libypspur keeps one static connection per process, so two connected clients would interleave calls
// on it from two worker threads.
std::atomic<bool> g_connected{false};
// Workers of destroyed clients that were still blocked inside libypspur (reported in Status).
std::atomic<int> g_stuck_workers{0};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(clock::now().time_since_epoch()).count();
}

std::string key_hex(int key) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%x", static_cast<unsigned>(key));
  return buf;
}

std::string ms(std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; }

// YP_get_error_state() only reports libypspur's own flag, set when a message-queue send or receive failed.
std::string error_state_text(int es) {
  return "YP_get_error_state() = " + std::to_string(es) +
         (es ? ", libypspur's flag for a failed message-queue send or receive" : ", no connection error flagged");
}

// The one message for a coordinator that stopped answering (a killed one leaves its queue behind: initex still
// succeeds, sends succeed until the queue is full, replies never come).
std::string stopped_answering(int key, const std::string& detail) {
  return "ypspur-coordinator (message-queue key " + key_hex(key) + ") stopped answering (" + detail +
         "): restart it (a coordinator killed with SIGKILL leaves its message queue behind; starting the "
         "coordinator again takes it over)";
}

}  // namespace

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

struct Client::Shared {
  detail::YpSpurApi api;
  ClientOptions opts;

  mutable std::mutex m;
  std::condition_variable cv_work;      // worker: tasks / pending velocity / quit
  std::condition_variable cv_watchdog;  // watchdog: quit
  std::condition_variable cv_exit;      // destructor: worker exited
  std::deque<std::function<void()>> tasks;
  std::optional<std::pair<double, double>> pending_vel;
  bool quit = false;
  bool worker_exited = false;
  bool abandoned = false;                   // guarded by m
  std::atomic<bool> abandoned_flag{false};  // the same, readable by the worker between libypspur calls
  bool holds_process_slot = false;

  State state = State::Disconnected;
  int msq_key = kDefaultMsqKey;
  Status st;  // counters, limits, last_error (state field filled on read)
  clock::time_point last_command{};
  bool watchdog_armed = false;
  bool drop_reported = false;

  // The call in progress on the worker (read by the watchdog without the mutex).
  std::atomic<std::int64_t> call_start_ns{0};
  std::atomic<const char*> call_name{nullptr};

  std::mutex cb_m;
  EventCallback cb;

  std::thread worker;
  std::thread watchdog;

  detail::SupervisorLink supervisor;

  // ---- helpers usable from any thread ----
  void emit(EventKind k, std::string msg) {
    std::lock_guard lk(cb_m);
    if (cb) cb(Event{k, std::move(msg)});
  }

  // Caller holds m. Returns true when this call made the transition (the caller then emits the event).
  bool mark_lost_locked(const std::string& why) {
    if (state == State::Lost) return false;
    state = State::Lost;
    st.last_error = why;
    watchdog_armed = false;
    pending_vel.reset();
    return true;
  }

  void mark_lost(const std::string& why) {
    bool changed;
    {
      std::lock_guard lk(m);
      changed = mark_lost_locked(why);
    }
    if (changed) emit(EventKind::ConnectionLost, why);
  }

  void fail(const std::string& why) {
    bool changed = false;
    {
      std::lock_guard lk(m);
      if (state == State::Connected) {
        state = State::Failed;
        st.last_error = why;
        watchdog_armed = false;
        pending_vel.reset();
        changed = true;
      }
    }
    if (changed) emit(EventKind::Failed, why);
  }

  // ---- worker-thread helpers ----
  // Thrown on the worker when a libypspur call finally returns after the client was destroyed: unwinds to
  // worker_main without making any further call.
  struct Abandoned {};

  template <class F>
  auto timed(const char* name, F&& f) {
    call_name.store(name);
    call_start_ns.store(now_ns());
    auto r = f();
    call_start_ns.store(0);
    if (abandoned_flag.load()) throw Abandoned{};
    return r;
  }

  bool lost() const {
    std::lock_guard lk(m);
    return state == State::Lost;
  }

  bool set_limits(const Limits& l) {
    return timed("YPSpur_set_vel", [&] { return api.set_vel(l.v); }) >= 0 &&
           timed("YPSpur_set_angvel", [&] { return api.set_angvel(l.w); }) >= 0 &&
           timed("YPSpur_set_accel", [&] { return api.set_accel(l.acc_v); }) >= 0 &&
           timed("YPSpur_set_angaccel", [&] { return api.set_angaccel(l.acc_w); }) >= 0;
  }

  // YP-Spur errors are sticky: after one -1 every call fails until YPSpur_initex. So: report, re-initialise
  // once (initex + limits), retry the call once. Returns the retried call's result, or nullopt.
  template <class F>
  std::optional<double> recover_and_retry(const char* name, F&& f) {
    if (lost()) return std::nullopt;  // a call overran: do not pile more calls onto a dead queue
    const int es = timed("YP_get_error_state", [&] { return api.get_error_state(); });
    Limits applied;
    int key;
    {
      std::lock_guard lk(m);
      ++st.failures;
      applied = st.applied;
      key = msq_key;
    }
    emit(EventKind::CommandFailed, std::string(name) + " returned -1 (" + error_state_text(es) +
                                       "); re-initialising on key " + key_hex(key));
    if (timed("YPSpur_initex", [&] { return api.initex(key); }) < 0) {
      // A coordinator that exits normally (SIGINT, SIGTERM) removes its queue: the connection is gone for good.
      fail("ypspur-coordinator (message-queue key " + key_hex(key) + ") stopped: " + name + " returned -1 (" +
           error_state_text(es) + ") and its message queue is gone; restart it");
      return std::nullopt;
    }
    if (!set_limits(applied)) {
      fail("ypspur-coordinator (message-queue key " + key_hex(key) + ") refuses commands: " + name +
           " returned -1 (" + error_state_text(es) + ") and setting the limits again failed too; restart it");
      return std::nullopt;
    }
    const double r = static_cast<double>(timed(name, f));
    if (r < 0) {
      fail("ypspur-coordinator (message-queue key " + key_hex(key) + ") refuses " + name + ": it returned -1 (" +
           error_state_text(es) + ") again after re-connecting; restart the coordinator");
      return std::nullopt;
    }
    {
      std::lock_guard lk(m);
      ++st.reinits;
    }
    emit(EventKind::Reinitialised, std::string("re-connected to ypspur-coordinator after ") + name + " returned -1 (" +
                                       error_state_text(es) + "); the retried call succeeded");
    return r;
  }

  // Run a libypspur call with sticky-error recovery. Returns the result (>= 0) or nullopt on failure.
  template <class F>
  std::optional<double> checked(const char* name, F&& f) {
    const double r = static_cast<double>(timed(name, f));
    if (r >= 0) return r;
    return recover_and_retry(name, f);
  }

  bool stop_now() {
    const bool a = checked("YPSpur_vel", [&] { return api.vel(0.0, 0.0); }).has_value();
    const bool b = checked("YPSpur_stop", [&] { return api.stop(); }).has_value();
    supervisor.notify('S');
    return a && b;
  }

  void run_velocity(double v, double w) {
    if (checked("YPSpur_vel", [&] { return api.vel(v, w); })) {
      // After the coordinator has it: the supervisor's command timeout counts from here.
      supervisor.notify(v != 0.0 || w != 0.0 ? 'M' : 'S');
      std::lock_guard lk(m);
      ++st.commands_sent;
    }
  }

  // YPSpur_get_vel as a heartbeat: a dead coordinator never answers it (stale queue: the watchdog declares the
  // connection lost after call_timeout) or it fails (queue removed: the sticky-error path ends in Failed).
  void heartbeat() {
    double v = 0, w = 0;
    if (checked("YPSpur_get_vel", [&] { return api.get_vel(&v, &w); })) {
      std::lock_guard lk(m);
      ++st.heartbeats;
    }
  }

  // ---- caller-side synchronous call through the worker ----
  // Waits until the task ran, the watchdog declared the connection lost (a call overran the call timeout),
  // or the overall budget (expected_calls x call timeout) ran out.
  template <class R, class Body>
  R call_sync(const char* what, int expected_calls, bool front, bool allow_disconnected, Body body) {
    auto prom = std::make_shared<std::promise<R>>();
    auto fut = prom->get_future();
    {
      std::lock_guard lk(m);
      check_usable_locked(what, allow_disconnected);
      auto task = [prom, body = std::move(body)]() mutable {
        try {
          if constexpr (std::is_void_v<R>) {
            body();
            prom->set_value();
          } else {
            prom->set_value(body());
          }
        } catch (const Abandoned&) {
          throw;  // to worker_main; nobody waits for this promise any more
        } catch (...) {
          prom->set_exception(std::current_exception());
        }
      };
      if (front)
        tasks.emplace_front(std::move(task));
      else
        tasks.emplace_back(std::move(task));
    }
    cv_work.notify_one();
    const auto deadline = clock::now() + opts.call_timeout * (expected_calls + 1);
    const auto slice = std::chrono::milliseconds(5);
    for (;;) {
      if (fut.wait_for(slice) == std::future_status::ready) return fut.get();
      {
        std::lock_guard lk(m);
        if (state == State::Lost) throw ConnectionLost(st.last_error);
      }
      if (clock::now() > deadline) {
        const std::string why = std::string(what) + " did not complete within " +
                                ms(opts.call_timeout * (expected_calls + 1)) +
                                ": ypspur-coordinator does not answer (stale message queue?)";
        mark_lost(why);
        throw ConnectionLost(why);
      }
    }
  }

  std::string last_error() const {
    std::lock_guard lk(m);
    return st.last_error;
  }

  void check_usable_locked(const char* what, bool allow_disconnected) const {
    switch (state) {
      case State::Connected: return;
      case State::Disconnected:
        if (allow_disconnected) return;
        throw CommandError(std::string(what) + ": not connected (call connect() first)");
      // The reason was worded once, when it happened; repeating the call's name around it adds nothing.
      case State::Lost:
        throw ConnectionLost(st.last_error);
      case State::Failed:
        throw CommandError(st.last_error);
    }
  }
};

namespace {

void worker_main(std::shared_ptr<Client::Shared> s) {
  const auto hb_period = s->opts.heartbeat_period;
  auto next_heartbeat = clock::now() + hb_period;
  std::unique_lock lk(s->m);
  for (;;) {
    auto ready = [&] { return s->quit || s->abandoned || !s->tasks.empty() || s->pending_vel; };
    if (hb_period.count() > 0)
      s->cv_work.wait_until(lk, next_heartbeat, ready);
    else
      s->cv_work.wait(lk, ready);
    if (s->abandoned) break;  // the client is gone; never call into libypspur again
    // The heartbeat is due whatever else is queued: a steady stream of commands must not hide a dead coordinator.
    if (hb_period.count() > 0 && clock::now() >= next_heartbeat) {
      next_heartbeat = clock::now() + hb_period;
      if (s->state == State::Connected && !s->quit) {
        lk.unlock();
        try {
          s->heartbeat();
        } catch (const Client::Shared::Abandoned&) {
        }
        lk.lock();
        continue;
      }
    }
    if (!s->tasks.empty()) {
      auto task = std::move(s->tasks.front());
      s->tasks.pop_front();
      lk.unlock();
      try {
        task();
      } catch (const Client::Shared::Abandoned&) {
      }
      lk.lock();
      continue;
    }
    if (s->pending_vel) {
      const auto [v, w] = *s->pending_vel;
      s->pending_vel.reset();
      lk.unlock();
      try {
        s->run_velocity(v, w);
      } catch (const Client::Shared::Abandoned&) {
      }
      lk.lock();
      continue;
    }
    if (s->quit) break;
  }
  s->worker_exited = true;
  if (s->abandoned) g_stuck_workers.fetch_sub(1);
  s->cv_exit.notify_all();
}

void watchdog_main(std::shared_ptr<Client::Shared> s) {
  using std::chrono::milliseconds;
  const auto period = std::clamp(std::min(s->opts.command_timeout, s->opts.call_timeout) / 10,
                                 milliseconds(1), milliseconds(10));
  std::unique_lock lk(s->m);
  while (!s->quit) {
    s->cv_watchdog.wait_for(lk, period);
    if (s->quit) break;
    std::vector<Event> events;

    const std::int64_t started = s->call_start_ns.load();
    if (started != 0 && s->state != State::Lost &&
        now_ns() - started > std::chrono::nanoseconds(s->opts.call_timeout).count()) {
      const char* name = s->call_name.load();
      const std::string why = stopped_answering(
          s->msq_key, std::string(name ? name : "a libypspur call") + " did not return within " + ms(s->opts.call_timeout));
      if (s->mark_lost_locked(why)) events.push_back(Event{EventKind::ConnectionLost, why});
    }

    // The dead-man supervisor must not vanish unnoticed (killed, crashed): without it a later death of this
    // process would leave the robot driving. Stop the robot and fail the client, so that the run ends.
    std::optional<std::string> supervisor_gone;
    if (s->state == State::Connected && s->supervisor.running() && s->supervisor.gone()) {
      s->pending_vel.reset();
      s->watchdog_armed = false;
      Client::Shared* raw = s.get();
      s->tasks.emplace_front([raw] { raw->stop_now(); });
      s->cv_work.notify_one();
      supervisor_gone = "the dead-man supervisor dichflow-tfrog-supervisor (pid " + std::to_string(s->supervisor.pid()) +
                        ") exited, so nothing would stop the robot if this process died: robot stopped; "
                        "start the run again";
    }

    if (s->state == State::Connected && s->watchdog_armed &&
        clock::now() - s->last_command > s->opts.command_timeout) {
      // The coordinator keeps executing the last YPSpur_vel for ever, so we must stop it ourselves.
      s->watchdog_armed = false;
      s->pending_vel.reset();
      ++s->st.watchdog_stops;
      Client::Shared* raw = s.get();  // tasks run on the worker, which owns a reference
      s->tasks.emplace_front([raw] { raw->stop_now(); });
      s->cv_work.notify_one();
      events.push_back(Event{EventKind::WatchdogStop,
                             "no command for " + ms(s->opts.command_timeout) + ": robot stopped"});
    }

    if (!events.empty() || supervisor_gone) {
      lk.unlock();
      for (auto& e : events) s->emit(e.kind, std::move(e.message));
      if (supervisor_gone) s->fail(*supervisor_gone);  // the stop task above still runs on the worker
      lk.lock();
    }
  }
}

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
