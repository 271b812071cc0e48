// Private to the client's source files: the state a Client shares with its worker and watchdog threads, and
// the discipline of every libypspur call (timed for the watchdog, sticky errors recovered once).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "dichflow/tfrog/client.hpp"
#include "supervisor_link.hpp"
#include "ypspur_api.hpp"

namespace dichflow::tfrog {


using clock = std::chrono::steady_clock;

// libypspur keeps one static connection per process, so two connected clients would interleave calls
// on it from two worker threads.
inline std::atomic<bool> g_connected{false};
// Workers of destroyed clients that were still blocked inside libypspur (reported in Status).
inline std::atomic<int> g_stuck_workers{0};

inline std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(clock::now().time_since_epoch()).count();
}

inline std::string key_hex(int key) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%x", static_cast<unsigned>(key));
  return buf;
}

inline std::string ms(std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; }

// YP_get_error_state() only reports libypspur's own flag, set when a message-queue send or receive failed.
inline std::string error_state_text(int es) {
  return "YP_get_error_state() = " + std::to_string(es) +
         (es ? ", libypspur's flag for a failed message-queue send or receive" : ", no connection error flagged");
}

// The one message for a coordinator that stopped answering (a killed one leaves its queue behind: initex still
// succeeds, sends succeed until the queue is full, replies never come).
inline std::string stopped_answering(int key, const std::string& detail) {
  return "ypspur-coordinator (message-queue key " + key_hex(key) + ") stopped answering (" + detail +
         "): restart it (a coordinator killed with SIGKILL leaves its message queue behind; starting the "
         "coordinator again takes it over)";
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

// The worker runs every libypspur call (commands, queued tasks, the heartbeat); the watchdog stops the robot when
// commands stop coming, declares the connection lost when a call overruns, and notices a vanished supervisor.
// Both hold a reference to Shared, so a worker stuck in libypspur outlives its Client safely.
void worker_main(std::shared_ptr<Client::Shared> s);
void watchdog_main(std::shared_ptr<Client::Shared> s);

}  // namespace dichflow::tfrog
