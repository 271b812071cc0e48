#include "connection.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>

#include <dichflow/log.hpp>

namespace dichflow::tfrog::stages {

namespace {

const char* const kConnectionParams[] = {"library",     "msq_key",         "max_v",           "max_omega",
                                         "max_accel_v", "max_accel_omega", "command_timeout", "call_timeout",
                                         "supervisor",  nullptr};

std::chrono::milliseconds to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long>(std::lround(seconds * 1000.0)));
}

void log_event(const Event& e) {
  const std::string text = "tfrog: " + to_string(e.kind) + ": " + e.message;
  switch (e.kind) {
    case EventKind::Connected: log_info(text); break;
    case EventKind::Reinitialised:
    case EventKind::WatchdogStop: log_warn(text); break;
    // A lost or failed connection fails the run with this very message (Connection listeners): say it once.
    // A command that failed is followed by one of those or by Reinitialised.
    case EventKind::CommandFailed:
    case EventKind::Failed:
    case EventKind::ConnectionLost: log_debug(text); break;
    default: log_error(text); break;
  }
}

}  // namespace

void declare_connection_params(ParamDeclarations& d) {
  d.param<std::string>("library", "", "libypspur to load: a file, or a directory holding libypspur.so; "
                                      "empty = libypspur.so.14, then libypspur.so from the linker's search path")
      .path();
  d.param<std::int64_t>("msq_key", kDefaultMsqKey,
                        "ypspur-coordinator message-queue key (coordinator default 0x7045 = 28741; "
                        "`ypspur-coordinator --msq-key K` takes K in decimal)")
      .range(1, 2147483647);
  d.param<double>("max_v", 0.5, "user limit on |v|; the limit set is min(this, the robot's MAX_VEL)")
      .range(0.001, 5.0).unit("m/s");
  d.param<double>("max_omega", 1.0, "user limit on |omega|; min(this, the robot's MAX_W)").range(0.001, 20.0).unit("rad/s");
  d.param<double>("max_accel_v", 0.5, "user limit on linear acceleration; min(this, MAX_ACC_V)")
      .range(0.001, 20.0).unit("m/s^2");
  d.param<double>("max_accel_omega", 1.0, "user limit on angular acceleration; min(this, MAX_ACC_W)")
      .range(0.001, 50.0).unit("rad/s^2");
  d.param<double>("command_timeout", 0.5,
                  "watchdog: stop the robot when no command arrived for longer than this (the coordinator "
                  "itself keeps the last command for ever)")
      .range(0.02, 10.0).unit("s");
  d.param<double>("call_timeout", 0.3,
                  "longest one libypspur call may take before the connection counts as lost "
                  "(coordinator gone or stale message queue)")
      .range(0.01, 10.0).unit("s");
  d.param<bool>("supervisor", true,
                "dead-man supervisor: a separate process (dichflow-tfrog-supervisor) that stops the robot when "
                "dichflow dies (kill -9, a crash) or stops sending commands for command_timeout (hung, SIGSTOP); "
                "see docs/safety.md");
}

ConnectionParams read_connection_params(const Config& c) {
  ConnectionParams p;
  p.library = c.get<std::string>("library");
  p.msq_key = static_cast<int>(c.get<std::int64_t>("msq_key"));
  p.limits = Limits{c.get<double>("max_v"), c.get<double>("max_omega"), c.get<double>("max_accel_v"),
                    c.get<double>("max_accel_omega")};
  p.command_timeout = to_ms(c.get<double>("command_timeout"));
  p.call_timeout = to_ms(c.get<double>("call_timeout"));
  p.supervisor = c.get<bool>("supervisor");
  return p;
}

const char* const* connection_param_names() { return kConnectionParams; }

Connection::~Connection() {
  std::lock_guard lk(m_);
  if (client_) client_->set_event_callback(nullptr);  // it points at this Connection
  client_.reset();  // stops the robot if still connected (stop_on_destroy)
}

std::shared_ptr<Client> Connection::acquire(const std::string& who) {
  std::lock_guard lk(m_);
  if (client_) {
    ++users_;
    return client_;
  }
  ClientOptions o;
  o.library_path = params_.library;
  o.user_limits = params_.limits;
  o.call_timeout = params_.call_timeout;
  o.command_timeout = params_.command_timeout;
  o.stop_on_destroy = true;
  o.supervisor = params_.supervisor;
  std::shared_ptr<Client> client;
  try {
    client = std::make_shared<Client>(o);
  } catch (const LibraryError& e) {
    throw LibraryError(std::string(e.what()) +
                       ". In a graph, that path is the `library` parameter of the tfrog.robot resource (or of the "
                       "stage); the shipped graphs take it as a variable: `--set ypspur_library=PATH` "
                       "(graphs/teach.yaml, graphs/repeat_online.yaml), `--set library=PATH` (teleop_drive.yaml)");
  }
  // The events come from the client's own threads: log them as the stage (or resource) that opened the connection,
  // so that --log-level tfrog=debug (or the stage's name) covers them.
  const LogContext* opener = current_log_context();
  client->set_event_callback([this, context = opener ? std::optional<LogContext>(*opener) : std::nullopt](const Event& e) {
    LogScope scope(context ? &*context : nullptr);
    on_event(e);
  });
  try {
    client->connect(params_.msq_key);
  } catch (const ConnectError& e) {
    const std::string what = e.what();
    if (what.find("another dichflow::tfrog::Client") != std::string::npos)
      throw ConnectError(who + ": " + what +
                         ". Stages of one graph that talk to the robot (tfrog.drive, tfrog.odometry) must share "
                         "one connection: declare a `tfrog.robot` resource and name it in each stage's `robot` "
                         "parameter");
    throw;
  }
  const Status st = client->status();
  log_info(who + ": connected to ypspur-coordinator (key " + std::to_string(params_.msq_key) + ") via " +
           client->library_file() + "; limits v " + std::to_string(st.applied.v) + " m/s, omega " +
           std::to_string(st.applied.w) + " rad/s, accel " + std::to_string(st.applied.acc_v) + " m/s^2, " +
           std::to_string(st.applied.acc_w) + " rad/s^2");
  client_ = std::move(client);
  users_ = 1;
  return client_;
}

void Connection::on_event(const Event& e) {
  log_event(e);
  if (e.kind != EventKind::ConnectionLost && e.kind != EventKind::Failed) return;
  std::lock_guard lk(listeners_m_);
  for (auto& [id, f] : listeners_) f(e.message);
}

int Connection::add_listener(std::function<void(const std::string&)> f) {
  std::lock_guard lk(listeners_m_);
  listeners_[next_listener_] = std::move(f);
  return next_listener_++;
}

void Connection::remove_listener(int id) {
  std::lock_guard lk(listeners_m_);
  listeners_.erase(id);
}

void Connection::release() {
  std::shared_ptr<Client> last;
  {
    std::lock_guard lk(m_);
    if (users_ == 0) return;
    if (--users_ == 0) last = std::move(client_);
  }
  // `last` dies here (outside the lock): the client's destructor stops the robot (stop_on_destroy) if it
  // is connected, and frees the process-wide connection slot; it never waits longer than ~2 x call_timeout.
}

ResourceSpec RobotResource::spec() {
  ResourceSpec s("tfrog.robot",
                 "The T-Frog motor board through ypspur-coordinator: the one libypspur connection of the process, "
                 "shared by tfrog.drive and tfrog.odometry (connected when the first of them starts)");
  declare_connection_params(s);
  return s;
}

void RobotResource::configure(const Config& c) { connection_ = std::make_shared<Connection>(read_connection_params(c)); }

void declare_robot_params(ParamDeclarations& d) {
  // Optional: a stage alone in a graph may take the connection parameters itself.
  d.resource("robot", "tfrog.robot",
             "the shared robot connection (a `tfrog.robot` resource); without it, this stage opens its own "
             "connection from its own parameters below (only one per process: two stages need the resource)")
      .spec()
      .default_value = std::string();
  declare_connection_params(d);
}

std::shared_ptr<Connection> connection_for(const Config& c, const std::string& stage_type) {
  if (c.was_set("robot")) {
    std::string given;
    for (auto* n = connection_param_names(); *n; ++n)
      if (c.was_set(*n)) given += (given.empty() ? "" : ", ") + std::string(*n);
    if (!given.empty())
      throw std::invalid_argument(stage_type + " names the robot resource '" + c.get<std::string>("robot") +
                                  "', so the connection parameters belong there, not here: " + given);
    return c.resource<RobotResource>("robot")->connection();
  }
  return std::make_shared<Connection>(read_connection_params(c));
}

}  // namespace dichflow::tfrog::stages
