#include "sim/drive.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rng.hpp"

namespace dichflow::sim {

struct DiffDrive::Noise {
  Xoshiro256 rng;
  explicit Noise(std::uint64_t seed) : rng(mix_seed(seed, 0xD21BEULL)) {}
};

Pose2D integrate_arc(const Pose2D& p, double ds, double dth) {
  Pose2D q = p;
  if (std::abs(dth) < 1e-9) {
    // Straight (or nearly): midpoint heading is exact to O(dth^2 * ds).
    const double th = p.theta + 0.5 * dth;
    q.x += ds * std::cos(th);
    q.y += ds * std::sin(th);
  } else {
    const double r = ds / dth;
    q.x += r * (std::sin(p.theta + dth) - std::sin(p.theta));
    q.y -= r * (std::cos(p.theta + dth) - std::cos(p.theta));
  }
  q.theta = wrap_angle(p.theta + dth);
  return q;
}

DiffDrive::DiffDrive(const DiffDriveConfig& cfg, const Pose2D& start)
    : cfg_(cfg), true_pose_(start), odom_pose_(start), noise_(std::make_unique<Noise>(cfg.seed)) {
  auto positive = [](double v, const char* what) {
    if (!(v > 0.0)) throw std::invalid_argument(std::string("DiffDrive: ") + what + " must be > 0");
  };
  positive(cfg.wheel_distance, "wheel_distance");
  positive(cfg.max_v, "max_v");
  positive(cfg.max_omega, "max_omega");
  positive(cfg.max_accel, "max_accel");
  positive(cfg.max_alpha, "max_alpha");
  const WheelNoise& n = cfg.noise;
  if (n.mult_sigma < 0 || n.add_sigma < 0)
    throw std::invalid_argument("DiffDrive: noise sigmas must be >= 0");
  if (!(n.scale_left > -1.0 && n.scale_right > -1.0))
    throw std::invalid_argument("DiffDrive: wheel scale errors must be > -1");
  const DriveDisturbance& q = cfg.disturbance;
  if (!(q.scale_left > -1.0 && q.scale_right > -1.0) || !std::isfinite(q.scale_left) || !std::isfinite(q.scale_right))
    throw std::invalid_argument("DiffDrive: disturbance wheel scales must be finite and > -1");
}

DiffDrive::~DiffDrive() = default;
DiffDrive::DiffDrive(DiffDrive&&) noexcept = default;
DiffDrive& DiffDrive::operator=(DiffDrive&&) noexcept = default;

void DiffDrive::command(const DriveCommand& cmd) {
  if (!std::isfinite(cmd.v) || !std::isfinite(cmd.omega))
    throw std::invalid_argument("DiffDrive: command must be finite");
  target_.v = std::clamp(cmd.v, -cfg_.max_v, cfg_.max_v);
  target_.omega = std::clamp(cmd.omega, -cfg_.max_omega, cfg_.max_omega);
}

void DiffDrive::reset(const Pose2D& pose) {
  true_pose_ = odom_pose_ = pose;
  vel_ = target_ = {};
}

void DiffDrive::step(double dt) {
  if (!(dt > 0.0)) throw std::invalid_argument("DiffDrive::step: dt must be > 0");
  // Each velocity ramps at its limit until it reaches the target, then holds; `mean` is its exact average
  // over the step (an infinite limit jumps at once).
  auto advance = [dt](double cur, double target, double limit, double& mean) {
    const double gap = target - cur;
    const double t_ramp = std::isinf(limit) ? 0.0 : std::min(dt, std::abs(gap) / limit);
    const double reached = t_ramp < dt ? target : cur + std::copysign(limit * dt, gap);
    mean = (0.5 * (cur + reached) * t_ramp + reached * (dt - t_ramp)) / dt;
    return reached;
  };
  double v_mean = 0.0, w_mean = 0.0;
  vel_.v = advance(vel_.v, target_.v, cfg_.max_accel, v_mean);
  vel_.omega = advance(vel_.omega, target_.omega, cfg_.max_alpha, w_mean);
  // Commanded wheel travel: what the encoders count (odometry), and, scaled by the disturbance, what the
  // wheels really travel (truth). Without a disturbance the truth is exactly the commanded arc.
  const double ds = v_mean * dt;
  const double dth = w_mean * dt;
  const double half_b = 0.5 * cfg_.wheel_distance;
  const double dl = ds - dth * half_b, dr = ds + dth * half_b;
  const DriveDisturbance& q = cfg_.disturbance;
  if (q.scale_left == 0.0 && q.scale_right == 0.0) {
    true_pose_ = integrate_arc(true_pose_, ds, dth);
    distance_ += std::abs(ds);
  } else {
    const double tl = dl * (1.0 + q.scale_left), tr = dr * (1.0 + q.scale_right);
    const double true_ds = 0.5 * (tl + tr);
    true_pose_ = integrate_arc(true_pose_, true_ds, (tr - tl) / cfg_.wheel_distance);
    distance_ += std::abs(true_ds);
  }
  time_ += dt;

  const WheelNoise& n = cfg_.noise;
  double ml = dl * (1.0 + n.scale_left), mr = dr * (1.0 + n.scale_right);
  if (n.mult_sigma > 0.0) {
    ml += dl * n.mult_sigma * noise_->rng.normal();
    mr += dr * n.mult_sigma * noise_->rng.normal();
  }
  if (n.add_sigma > 0.0 && (dl != 0.0 || dr != 0.0)) {
    const double s = n.add_sigma * std::sqrt(dt);
    ml += s * noise_->rng.normal();
    mr += s * noise_->rng.normal();
  }
  odom_pose_ = integrate_arc(odom_pose_, 0.5 * (ml + mr), (mr - ml) / cfg_.wheel_distance);
}

}  // namespace dichflow::sim
