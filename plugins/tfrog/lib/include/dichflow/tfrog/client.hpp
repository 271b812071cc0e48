// A YP-Spur client for T-Frog motor boards, loading libypspur at run time (dlopen).
//
// Threading: libypspur is not thread-safe and a coordinator killed with SIGKILL leaves a stale message
// queue on which every getter blocks forever. So every libypspur call runs on ONE worker thread fed by a
// command queue, and every call has a timeout. A call that overruns marks the connection LOST; the worker
// may stay stuck inside libypspur for ever, so the destructor never joins a stuck worker: it detaches it.
// The worker and the watchdog share ownership of the library handle and the state (shared_ptr), so a
// detached worker never touches freed memory; the user's event callback is cleared before detaching.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace dichflow::tfrog {

/// Base of all client errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
/// libypspur (or one of its symbols) could not be loaded.
class LibraryError : public Error {
 public:
  using Error::Error;
};
/// Connecting failed (no coordinator, bad robot parameters, another client connected in this process).
class ConnectError : public Error {
 public:
  using Error::Error;
};
/// A call did not return within the call timeout: the coordinator is gone or its queue is stale.
class ConnectionLost : public Error {
 public:
  using Error::Error;
};
/// A call returned an error and re-initialising did not help (or the client is not connected).
class CommandError : public Error {
 public:
  using Error::Error;
};
/// Bad option values or arguments.
class ConfigError : public Error {
 public:
  using Error::Error;
};

inline constexpr int kDefaultMsqKey = 0x7045;

/// YP-Spur coordinate systems (values are YP-Spur's CS_* constants).
enum class Frame : int { BS = 0, SP = 1, GL = 2, LC = 3, FS = 4, BL = 5 };

/// Velocity / acceleration limits [m/s, rad/s, m/s^2, rad/s^2].
struct Limits {
  double v = 0.5;
  double w = 1.5;
  double acc_v = 0.5;
  double acc_w = 1.5;
};

struct ClientOptions {
  /// Empty: dlopen "libypspur.so.14", then "libypspur.so" (the dynamic linker's search path).
  /// Otherwise a file to dlopen, or a directory holding libypspur.so (the tests point it at the stand-in).
  std::string library_path;
  /// The user's own maxima; the limits set on the coordinator are min(robot maximum, user maximum).
  Limits user_limits{};
  /// Longest a single libypspur call may take before the connection counts as lost.
  std::chrono::milliseconds call_timeout{300};
  /// Watchdog: stop the robot when no send() arrived for longer than this.
  std::chrono::milliseconds command_timeout{500};
  /// Stop the robot (vel(0,0), stop) when the client is destroyed.
  bool stop_on_destroy = true;
  /// Heartbeat: YPSpur_get_vel this often on the worker, whatever else is sent, so that a coordinator that
  /// died is noticed within period + call_timeout even by a client that only sends (YPSpur_vel is a msgsnd that
  /// keeps succeeding on a dead coordinator's queue until it is full). 0 = off.
  std::chrono::milliseconds heartbeat_period{200};
  /// Dead-man supervisor: a separate process (`dichflow-tfrog-supervisor`) with its own libypspur connection
  /// that stops the robot when this process dies (SIGKILL, a crash, the OOM killer) or stops reporting
  /// commands for longer than command_timeout (hung, SIGSTOP). Started by connect(); see docs/safety.md.
  bool supervisor = true;
  /// The supervisor binary. Empty: $DICHFLOW_TFROG_SUPERVISOR if set, else `dichflow-tfrog-supervisor` in the
  /// directory of the module (plugin or program) this client is linked into.
  std::string supervisor_path;
};

enum class State { Disconnected, Connected, Lost, Failed };
std::string to_string(State s);

enum class EventKind {
  Connected,       ///< initex succeeded and limits were set
  WatchdogStop,    ///< no command for longer than command_timeout: stop sent
  CommandFailed,   ///< a libypspur call returned -1 (message carries YP_get_error_state)
  Reinitialised,   ///< after a failure, initex + limits succeeded and the call was retried
  Failed,          ///< re-initialising did not help; the client stays in State::Failed
  ConnectionLost,  ///< a call overran the call timeout
  Dropped,         ///< send() while not connected
};
std::string to_string(EventKind k);

struct Event {
  EventKind kind;
  std::string message;
};
/// Called from the client's worker or watchdog thread; must be quick, thread-safe and must not call back
/// into the Client's destructor. It is never called after the Client's destructor has returned.
using EventCallback = std::function<void(const Event&)>;

struct Pose {
  double x = 0, y = 0, theta = 0;  ///< [m, m, rad]
  double stamp = 0;                ///< coordinator time of the data (Unix seconds)
};
struct Velocity {
  double v = 0, w = 0;  ///< [m/s, rad/s]
  double stamp = 0;
};

/// What send() did with a command.
struct SendResult {
  bool accepted = false;  ///< queued for the robot (false when not connected)
  bool clamped = false;   ///< v or w were reduced to the limits
  double v = 0, w = 0;    ///< the values queued
};

struct Status {
  State state = State::Disconnected;
  std::string last_error;
  Limits robot_maxima{};   ///< read with YP_get_parameter(MAX_VEL, MAX_W, MAX_ACC_V, MAX_ACC_W)
  Limits applied{};        ///< set on the coordinator
  std::uint64_t commands_sent = 0;     ///< YPSpur_vel calls that returned success
  std::uint64_t commands_replaced = 0; ///< pending commands overwritten by a newer send() before running
  std::uint64_t commands_dropped = 0;  ///< send() while not connected
  std::uint64_t watchdog_stops = 0;
  std::uint64_t reinits = 0;
  std::uint64_t failures = 0;          ///< calls that returned -1
  int stuck_workers_in_process = 0;    ///< workers of destroyed clients still blocked in libypspur
  std::uint64_t heartbeats = 0;        ///< YPSpur_get_vel heartbeats answered
  int supervisor_pid = -1;             ///< the dead-man supervisor's pid (-1: none)
};

class Client {
 public:
  /// Loads libypspur and resolves its symbols; throws LibraryError naming the file, the dlerror() text
  /// and what to do. Does not talk to a coordinator yet.
  explicit Client(ClientOptions options = {});
  /// Stops the robot (if connected and stop_on_destroy), stops the watchdog, and joins the worker, or
  /// detaches it when it is stuck. Never blocks longer than about 2 x call_timeout.
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// YPSpur_initex(msq_key); read the robot maxima; set the four limits; arm the watchdog.
  /// Throws ConnectError (no coordinator answers on the key, bad maxima, another client connected in this
  /// process) or ConnectionLost (the coordinator does not answer: stale queue). Allowed again after Failed.
  void connect(int msq_key = kDefaultMsqKey);

  /// Queue a velocity command, clamped to the applied limits. Never blocks on libypspur: if the worker is
  /// busy, the newest command replaces the pending one. Throws ConfigError for non-finite values.
  SendResult send(double v, double w);
  /// Stop now: drop any pending command, then YPSpur_vel(0, 0) and YPSpur_stop(). Waits at most the call
  /// timeout; returns true when both calls succeeded. Never throws.
  bool stop_robot() noexcept;
  /// YPSpur_free: wheels free (servo off).
  void free_wheels();
  void freeze();
  /// Sends (0, 0) first so that no command stored while frozen takes effect, then YPSpur_unfreeze.
  void unfreeze();

  /// Odometry; throw ConnectionLost on timeout, CommandError on error.
  Pose pose(Frame frame = Frame::GL);
  Velocity velocity();
  void set_pose(Frame frame, double x, double y, double theta);

  Status status() const;
  State state() const;
  void set_event_callback(EventCallback cb);
  /// The file that was actually loaded.
  const std::string& library_file() const;

  struct Shared;  // implementation detail, shared with the worker and watchdog threads

 private:
  std::shared_ptr<Shared> shared_;
};

}  // namespace dichflow::tfrog
