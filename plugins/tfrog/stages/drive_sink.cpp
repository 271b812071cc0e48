// tfrog.drive: velocity commands to the T-Frog. Never blocks the graph on the coordinator: send() only
// queues (the client's worker thread talks to libypspur), stop waits at most the client's call timeout.
#include "stages.hpp"

#include <stdexcept>

#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>

namespace dichflow::tfrog::stages {

StageSpec Drive::spec() {
  StageSpec s("tfrog.drive",
              "Drives a T-Frog (YP-Spur) robot: sends each command, stops on stop=true, when commands stop "
              "arriving (watchdog) and whenever the graph ends");
  s.sink().input<msgs::VelocityCommand>(
      "command", "velocity command, clamped to the limits; stop=true stops the robot now");
  declare_robot_params(s);
  return s;
}

void Drive::configure(const Config& c) {
  name_ = c.name();
  connection_ = connection_for(c, "tfrog.drive");
}

void Drive::start() {
  client_ = connection_->acquire("tfrog.drive '" + name_ + "'");
  // Second Ctrl-C exits at once without stopping the graph: stop the robot on that path too.
  hook_ = add_emergency_hook([weak = std::weak_ptr<Client>(client_)] {
    if (auto c = weak.lock()) c->stop_robot();
  });
  stopped_ = false;
}

void Drive::process(ProcessContext& ctx) {
  const auto& cmd = ctx.in<msgs::VelocityCommand>("command");
  const State st = client_->state();
  if (st == State::Lost || st == State::Failed)
    throw std::runtime_error("the connection to ypspur-coordinator is " + to_string(st) + ": " +
                             client_->status().last_error);
  if (cmd.stop) {
    // Repeated stop commands (lost localisation, end of route) need no further calls: the robot stands.
    if (!stopped_) {
      if (!client_->stop_robot() && client_->state() != State::Connected)
        throw std::runtime_error("stopping the robot failed: " + client_->status().last_error);
      stopped_ = true;
    }
    return;
  }
  client_->send(cmd.v, cmd.omega);  // ConfigError for non-finite values
  stopped_ = false;
}

void Drive::stop() {
  if (hook_ >= 0) {
    remove_emergency_hook(hook_);
    hook_ = -1;
  }
  if (client_) {
    client_->stop_robot();
    client_.reset();
    connection_->release();
  }
}

Drive::~Drive() {
  // stop() is always called after start(); this only matters if an embedder forgot.
  try {
    stop();
  } catch (...) {
  }
}

}  // namespace dichflow::tfrog::stages
