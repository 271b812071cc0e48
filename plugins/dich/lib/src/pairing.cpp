#include "dich/pairing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include <opencv2/core.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dich/shift.hpp"
#include "dich/teach_memory.hpp"

namespace dich {

const char* to_string(PairingStatus s) {
  switch (s) {
    case PairingStatus::warming_up: return "warming_up";
    case PairingStatus::searching: return "searching";
    case PairingStatus::tracking: return "tracking";
    case PairingStatus::lost: return "lost";
    case PairingStatus::uncertain: return "uncertain";
  }
  return "?";
}

namespace {

// Weighted least squares i = m*k + b over one point per column.
template <class P>
bool least_squares(const std::vector<const P*>& pts, double& m, double& b) {
  double sw = 0, sj = 0, si = 0;
  for (const P* p : pts) {
    sw += p->w;
    sj += p->w * p->k;
    si += p->w * p->i;
  }
  if (pts.size() < 2 || sw <= 0) return false;
  const double mj = sj / sw, mi = si / sw;
  double sjj = 0, sji = 0;
  for (const P* p : pts) {
    sjj += p->w * (p->k - mj) * (p->k - mj);
    sji += p->w * (p->k - mj) * (p->i - mi);
  }
  if (sjj <= 1e-12) return false;
  m = sji / sjj;
  b = mi - m * mj;
  return true;
}

}  // namespace

PairingTracker::PairingTracker(std::shared_ptr<const TeachMemory> teach, const AroiParams& aroi,
                               const SimilarityParams& sim, const PairingParams& pairing)
    : teach_(std::move(teach)),
      aroi_(aroi),
      sim_(sim),
      p_(pairing),
      cache_(teach_, aroi.side(), sim.beta,
             sim.teach_cache_images > 0 ? static_cast<size_t>(sim.teach_cache_images)
                                        : static_cast<size_t>(pairing.w_t + 32),
             sim.kernel) {
  aroi_.validate();
  sim_.validate();
  p_.validate();
  if (p_.global.min_columns > p_.w_r)
    throw ParameterError("PairingParams.global.min_columns must be <= w_r (got " +
                         std::to_string(p_.global.min_columns) + " > " + std::to_string(p_.w_r) + ")");
  if (teach_->size() == 0) throw InputError("pairing: the teach memory is empty");
  if (teach_->width() < aroi_.side() || teach_->height() < aroi_.side())
    throw InputError("pairing: teach J smaller than the aROI side");
  reset();
}

void PairingTracker::reset() {
  history_.clear();
  next_j_ = 0;
  report_ = GlobalSearchReport{};
  initialized_ = p_.initial == InitialMode::start_of_route;
  start_checking_ = initialized_ && p_.global.start_check > 0;
  m_ = p_.initial_slope;
  b_ = p_.initial_intercept;
  // Start of route: the position is known to about a teach image, the rate only to the allowed slopes (the repeat
  // may run at another speed than the teach): a standard deviation of a quarter of their range.
  const double rate_sd = std::max(0.05, (p_.slope_max - p_.slope_min) / 4);
  set_state(b_, m_, 1.0, rate_sd * rate_sd, 0.0);
  rejected_.clear();
  unsupported_ = 0;
  agree_streak_ = 0;
  next_k_ = 0;
  energy_.clear();
  observed_rate_ = std::numeric_limits<double>::quiet_NaN();
  heading_.clear();
  neighbourhood_dx_ = 0;
  last_ = PairingResult{};
}

void PairingTracker::set_state(double x, double v, double pxx, double pvv, double pxv) {
  k_state_ = next_k_ > 0 ? next_k_ - 1 : 0;
  x_ = x;
  v_ = v;
  pxx_ = pxx;
  pvv_ = pvv;
  pxv_ = pxv;
  m_ = v_;
  b_ = x_ - v_ * k_state_;
}

double PairingTracker::age_weight(double k) const {
  if (p_.fit_half_life <= 0 || history_.empty()) return 1.0;
  return std::exp2(-(history_.back().k - k) / p_.fit_half_life);
}

// Age-weighted fraction of the columns with a candidate within inlier_distance of the line i = m*k + b.
double PairingTracker::support(const std::vector<Point>& pts, double m, double b) const {
  double total = 0, hit = 0;
  for (size_t e = 0; e < history_.size(); ++e) total += age_weight(history_[e].k);
  size_t q = 0;
  while (q < pts.size()) {
    const int col = pts[q].col;
    bool near = false;
    for (; q < pts.size() && pts[q].col == col; ++q) near = near || std::abs(pts[q].i - (m * pts[q].k + b)) <= p_.inlier_distance;
    if (near) hit += age_weight(history_[static_cast<size_t>(col)].k);
  }
  return total > 0 ? hit / total : 0.0;
}

void PairingTracker::observe_rate(double rate) {
  if (p_.trend == TrendMode::kalman && std::isfinite(rate) && rate > 0) observed_rate_ = rate;
}

const RepeatFeatures& PairingTracker::current_features() const {
  if (history_.empty()) throw InputError("pairing: no repeat image pushed yet");
  return history_.back().features;
}

// Variance of the rate of a line found over the recent columns: about a teach image of position error at each
// end of their span, at least 0.3^2.
double PairingTracker::initial_rate_variance() const {
  const size_t first = history_.size() > static_cast<size_t>(p_.w_r) ? history_.size() - p_.w_r : 0;
  const double span = history_.empty() ? 0.0 : history_.back().k - history_[first].k;
  const double sd = span > 0 ? std::max(0.3, 1.0 / span) : 1.0;
  return sd * sd;
}

double PairingTracker::refine_peak(const Entry& e, double i) const {
  const auto at = [&](double x, float& v) {
    if (x < 0) return false;
    const auto it = e.s.find(static_cast<std::uint32_t>(x));
    if (it == e.s.end()) return false;
    v = it->second;
    return true;
  };
  float l, c, r;
  if (!at(i - 1, l) || !at(i, c) || !at(i + 1, r)) return i;
  const double curv = static_cast<double>(l) - 2.0 * c + r;
  if (!(curv < -1e-12) || c < l || c < r) return i;  // not a strict maximum
  return i + std::clamp(0.5 * (static_cast<double>(l) - r) / curv, -0.5, 0.5);
}

float PairingTracker::s_of(const Entry& e, std::int64_t i) const {
  auto it = e.s.find(static_cast<std::uint32_t>(i));
  return it == e.s.end() ? 0.0f : it->second;
}

std::pair<std::int64_t, std::int64_t> PairingTracker::window_for(double centre) const {
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());
  const std::int64_t w = p_.w_t;
  if (n <= w) return {0, n};
  std::int64_t lo = static_cast<std::int64_t>(std::llround(centre)) - w / 2;
  lo = std::clamp<std::int64_t>(lo, 0, n - w);  // symmetric window moved inside the record
  return {lo, lo + w};
}

// Computes every missing S(i, e) for the listed (teach range per entry) cells, in parallel.
size_t PairingTracker::ensure(std::int64_t lo, std::int64_t hi, size_t first_entry) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> todo;  // (teach i, entry)
  for (size_t e = first_entry; e < history_.size(); ++e)
    for (std::int64_t i = lo; i < hi; ++i)
      if (!history_[e].s.count(static_cast<std::uint32_t>(i)))
        todo.emplace_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(e));
  compute_cells(todo);
  return todo.size();
}

// Fills S for the (teach i, entry) cells, in parallel over cells, so the work balances freely over threads (one
// new repeat column = w_t cells of different teach images; one new teach row = w_r cells of one image). The
// cache builds a teach image that newly entered the window once, whichever thread asks first.
void PairingTracker::compute_cells(std::vector<std::pair<std::uint32_t, std::uint32_t>>& todo) {
  if (todo.empty()) return;
  std::sort(todo.begin(), todo.end());
  std::vector<float> out(todo.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, todo.size(), 2), [&](const tbb::blocked_range<size_t>& r) {
    std::shared_ptr<const TeachFeatures> tf;
    for (size_t k = r.begin(); k != r.end(); ++k) {
      if (!tf || k == r.begin() || todo[k].first != todo[k - 1].first) tf = cache_.get(todo[k].first);
      out[k] = static_cast<float>(similarity(*tf, history_[todo[k].second].features, sim_.border, sim_.kernel));
    }
  });
  for (size_t k = 0; k < todo.size(); ++k) history_[todo[k].second].s[todo[k].first] = out[k];
}

std::vector<PairingTracker::Point> PairingTracker::points(std::int64_t lo, std::int64_t hi, size_t first_entry,
                                                           const std::vector<std::int64_t>* band_lo,
                                                           const std::vector<std::int64_t>* band_hi) const {
  // Candidate points: strongest local maxima of each column, weight = column z-score.
  std::vector<Point> pts;
  std::vector<float> v;
  // Row statistics (normalise_rows) over the cells of the map that exist (a band covers a row only partly).
  std::int64_t rlo = lo, rhi = hi;
  if (band_lo) {
    rlo = std::numeric_limits<std::int64_t>::max();
    rhi = std::numeric_limits<std::int64_t>::min();
    for (size_t e = first_entry; e < history_.size(); ++e) {
      rlo = std::min(rlo, (*band_lo)[e - first_entry]);
      rhi = std::max(rhi, (*band_hi)[e - first_entry]);
    }
  }
  std::vector<double> row_mean, row_inv;
  if (p_.normalise_rows && rhi > rlo) {
    row_mean.assign(static_cast<size_t>(rhi - rlo), 0.0);
    row_inv.assign(static_cast<size_t>(rhi - rlo), 0.0);
    std::vector<double> sq(row_mean.size(), 0.0), cnt(row_mean.size(), 0.0);
    for (size_t e = first_entry; e < history_.size(); ++e) {
      const std::int64_t a = band_lo ? (*band_lo)[e - first_entry] : lo;
      const std::int64_t z = band_hi ? (*band_hi)[e - first_entry] : hi;
      for (std::int64_t i = a; i < z; ++i) {
        const double x = s_of(history_[e], i);
        row_mean[i - rlo] += x;
        sq[i - rlo] += x * x;
        cnt[i - rlo] += 1;
      }
    }
    for (size_t r = 0; r < row_mean.size(); ++r) {
      if (cnt[r] < 2) continue;  // one cell: no statistics, the row is left out (inv 0)
      row_mean[r] /= cnt[r];
      const double var = sq[r] / cnt[r] - row_mean[r] * row_mean[r];
      row_inv[r] = var > 1e-12 ? 1.0 / std::sqrt(var) : 0.0;
    }
  }
  for (size_t e = first_entry; e < history_.size(); ++e) {
    const std::int64_t a = band_lo ? (*band_lo)[e - first_entry] : lo;
    const std::int64_t z = band_hi ? (*band_hi)[e - first_entry] : hi;
    if (z - a < 1) continue;
    v.resize(static_cast<size_t>(z - a));
    for (std::int64_t i = a; i < z; ++i) v[static_cast<size_t>(i - a)] = s_of(history_[e], i);
    if (!row_mean.empty())
      for (std::int64_t i = a; i < z; ++i)
        v[static_cast<size_t>(i - a)] =
            static_cast<float>((v[static_cast<size_t>(i - a)] - row_mean[i - rlo]) * row_inv[i - rlo]);
    double mean = 0, sq = 0;
    for (float x : v) mean += x;
    mean /= v.size();
    for (float x : v) sq += (x - mean) * (x - mean);
    const double sd = std::sqrt(sq / v.size());
    if (!(sd > 1e-9)) continue;  // flat column (e.g. no aROIs): no evidence
    std::vector<std::pair<float, size_t>> maxima;
    // A maximum on the window border is only a candidate where the border is the record's end: otherwise the
    // real peak may lie just outside, and the border point would drag the fit (e.g. old columns of a steep
    // trend fall below a window centred on the newest prediction).
    const std::int64_t n_teach = static_cast<std::int64_t>(teach_->size());
    for (size_t k = 0; k < v.size(); ++k) {
      const bool left = k == 0 ? a == 0 : v[k] >= v[k - 1];
      const bool right = k + 1 == v.size() ? z == n_teach : v[k] > v[k + 1];
      if (left && right && v[k] > mean) maxima.emplace_back(v[k], k);
    }
    std::sort(maxima.begin(), maxima.end(), [](auto& x, auto& y) { return x.first > y.first || (x.first == y.first && x.second < y.second); });
    const size_t K = std::min(maxima.size(), static_cast<size_t>(p_.candidates_per_column));
    for (size_t k = 0; k < K; ++k)
      pts.push_back(Point{history_[e].k, static_cast<double>(a + maxima[k].second), (maxima[k].first - mean) / sd,
                          static_cast<int>(e)});
  }
  return pts;
}

PairingTracker::Fit PairingTracker::fit(const std::vector<Point>& pts, std::uint64_t salt) const {
  Fit best;
  if (pts.size() < 2) return best;
  const double d = p_.inlier_distance;
  auto score_line = [&](double m, double b, std::vector<const Point*>* inl) {
    // Best inlier per column (points are grouped by column in order).
    double score = 0;
    int cols = 0;
    size_t k = 0;
    while (k < pts.size()) {
      const int col = pts[k].col;
      const Point* bestp = nullptr;
      for (; k < pts.size() && pts[k].col == col; ++k)
        if (std::abs(pts[k].i - (m * pts[k].k + b)) <= d && (!bestp || pts[k].w > bestp->w)) bestp = &pts[k];
      if (bestp) {
        score += bestp->w * age_weight(bestp->k);
        ++cols;
        if (inl) inl->push_back(bestp);
      }
    }
    return std::make_pair(score, cols);
  };
  auto consider = [&](const Point& a, const Point& b) {
    if (a.col == b.col) return;
    if (a.k == b.k) return;
    const double m = (b.i - a.i) / (b.k - a.k);
    if (m < p_.slope_min || m > p_.slope_max) return;
    const double c = a.i - m * a.k;
    const auto [score, cols] = score_line(m, c, nullptr);
    if (score > best.score) best = Fit{true, m, c, cols, score};
  };
  const size_t np = pts.size();
  const size_t pairs = np * (np - 1) / 2;
  if (pairs <= static_cast<size_t>(p_.ransac_iterations)) {
    for (size_t x = 0; x < np; ++x)
      for (size_t y = x + 1; y < np; ++y) consider(pts[x], pts[y]);
  } else {
    std::mt19937_64 rng(p_.seed ^ (salt * 0x9E3779B97F4A7C15ULL));
    std::uniform_int_distribution<size_t> pick(0, np - 1);
    for (int it = 0; it < p_.ransac_iterations; ++it) {
      const size_t x = pick(rng), y = pick(rng);
      if (x != y) consider(pts[x], pts[y]);
    }
  }
  if (!best.ok) return best;
  // Least-squares refit on the inliers, twice (the refitted line may gain or lose inliers), weighted by the
  // points' z-scores and ages.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<const Point*> inl;
    score_line(best.m, best.b, &inl);
    std::vector<Point> weighted;
    weighted.reserve(inl.size());
    for (const Point* q : inl) weighted.push_back(Point{q->k, q->i, q->w * age_weight(q->k), q->col});
    std::vector<const Point*> wp;
    for (const Point& q : weighted) wp.push_back(&q);
    double m, b;
    if (!least_squares(wp, m, b) || m < p_.slope_min || m > p_.slope_max) break;
    const auto [score, cols] = score_line(m, b, nullptr);
    if (cols < best.inlier_columns) break;  // the refit must not lose consensus
    best = Fit{true, m, b, cols, score};
  }
  // Residual statistics of the final inliers.
  std::vector<const Point*> inl;
  score_line(best.m, best.b, &inl);
  // Residuals weighted by age like the fit itself: when the robot speeds up or slows down, a straight line fits
  // the old columns worse, and that is not doubt about where the newest column lies.
  const double n = static_cast<double>(inl.size());
  double km = 0, r2 = 0, skk = 0, wsum = 0;
  for (const Point* q : inl) km += q->k;
  km = n > 0 ? km / n : 0;
  for (const Point* q : inl) {
    const double r = q->i - (best.m * q->k + best.b);
    const double a = age_weight(q->k);
    r2 += a * r * r;
    wsum += a;
    skk += (q->k - km) * (q->k - km);
  }
  best.sigma2 = n > 2 && wsum > 0 ? r2 / wsum * n / (n - 2) : 0.0;
  best.k_mean = km;
  best.skk = skk;
  return best;
}

// Coarse place map: for teach image i and recent repeat image e (from `first`), the max over horizontal shifts
// of the Pearson correlation of the overlapping coarse descriptor parts (at least 0). Repeat statistics per
// (entry, shift) are shared by every teach image.
void PairingTracker::coarse_map(size_t first, std::vector<float>& C) const {
  const size_t E = history_.size() - first;
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());
  const int cw = teach_->coarse_width(), ch = teach_->coarse_height();
  const int S = std::min(p_.global.coarse_shift, cw - 1);
  const int nshift = 2 * S + 1;
  struct Stat {
    double sum, sq;
  };
  std::vector<Stat> rstat(E * nshift);
  for (size_t e = 0; e < E; ++e) {
    const float* r = history_[first + e].coarse.data();
    for (int s = -S; s <= S; ++s) {
      // teach column c matches repeat column c + s
      double a = 0, b = 0;
      for (int y = 0; y < ch; ++y)
        for (int c = std::max(0, -s); c < std::min(cw, cw - s); ++c) {
          const double x = r[y * cw + c + s];
          a += x;
          b += x * x;
        }
      rstat[e * nshift + (s + S)] = {a, b};
    }
  }
  tbb::parallel_for(std::int64_t(0), n, [&](std::int64_t i) {
    const float* t = teach_->coarse(static_cast<size_t>(i));
    for (int s = -S; s <= S; ++s) {
      const int c0 = std::max(0, -s), c1 = std::min(cw, cw - s);
      const double cnt = static_cast<double>(ch) * (c1 - c0);
      double ta = 0, tb = 0;
      for (int y = 0; y < ch; ++y)
        for (int c = c0; c < c1; ++c) {
          ta += t[y * cw + c];
          tb += double(t[y * cw + c]) * t[y * cw + c];
        }
      const double tvar = tb - ta * ta / cnt;
      for (size_t e = 0; e < E; ++e) {
        const float* r = history_[first + e].coarse.data();
        float cross = 0;
        for (int y = 0; y < ch; ++y) {
          const float* tr = t + y * cw;
          const float* rr = r + y * cw + s;
          for (int c = c0; c < c1; ++c) cross += tr[c] * rr[c];
        }
        const Stat rs = rstat[e * nshift + (s + S)];
        const double rvar = rs.sq - rs.sum * rs.sum / cnt;
        const double num = cross - ta * rs.sum / cnt;
        const double v = (tvar > 1e-9 && rvar > 1e-9) ? num / std::sqrt(tvar * rvar) : 0.0;
        float& dst = C[static_cast<size_t>(i) * E + e];
        dst = std::max(dst, static_cast<float>(v));
      }
    }
  });
}

// Appearance map: for teach image i and recent repeat image e, minus the smallest mean absolute difference of
// the standardised thumbnails over horizontal shifts of up to appearance_shift pixels (overlap only). A J
// without a thumbnail (all zeros) gives a flat column or row, i.e. no evidence after the z-scores.
void PairingTracker::appearance_map(size_t first, std::vector<float>& A) const {
  const size_t E = history_.size() - first;
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());
  const int W = kAppearanceWidth, H = kAppearanceHeight, S = p_.global.appearance_shift;
  tbb::parallel_for(std::int64_t(0), n, [&](std::int64_t i) {
    const float* t = teach_->appearance(static_cast<size_t>(i));
    for (size_t e = 0; e < E; ++e) {
      const float* r = history_[first + e].appearance.data();
      float best = std::numeric_limits<float>::max();
      for (int s = -S; s <= S; ++s) {
        // repeat column c + s shows what teach column c shows (content moved right by s)
        const int c0 = std::max(0, -s), c1 = std::min(W, W - s);
        float d = 0;
        for (int y = 0; y < H; ++y)
          for (int c = c0; c < c1; ++c) d += std::abs(t[y * W + c] - r[y * W + c + s]);
        best = std::min(best, d / static_cast<float>(H * (c1 - c0)));
      }
      A[static_cast<size_t>(i) * E + e] = -best;
    }
  });
}

// Each column (repeat image) of an n x E map to mean 0, sd 1 over the teach images (flat: all 0).
void PairingTracker::zscore_columns(std::vector<float>& M, std::int64_t n, size_t E) {
  for (size_t e = 0; e < E; ++e) {
    double mean = 0, sq = 0;
    for (std::int64_t i = 0; i < n; ++i) mean += M[i * E + e];
    mean /= n;
    for (std::int64_t i = 0; i < n; ++i) sq += (M[i * E + e] - mean) * (M[i * E + e] - mean);
    const double sd = std::sqrt(sq / n);
    for (std::int64_t i = 0; i < n; ++i) M[i * E + e] = sd > 1e-9 ? static_cast<float>((M[i * E + e] - mean) / sd) : 0.0f;
  }
}

bool PairingTracker::global_search(size_t& evaluations, double prior) {
  const GlobalSearchParams& g = p_.global;
  report_ = GlobalSearchReport{};
  report_.ran = true;
  const size_t first = history_.size() > static_cast<size_t>(p_.w_r) ? history_.size() - p_.w_r : 0;
  const size_t E = history_.size() - first;
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());
  // Short records are searched on the full similarity over the whole record (later steps reuse the cells); it
  // does not depend on the coarse descriptor, which a J without a clear structure at 8x8 blocks does not support.
  const bool exhaustive = exhaustive_search();

  if (exhaustive && g.appearance_weight <= 0) {
    // Without the appearance (thesis preset): the full map over the whole record, then the ordinary fit.
    evaluations += ensure(0, n, first);
    const std::vector<Point> pts = points(0, n, first, nullptr, nullptr);
    const Fit f = fit(pts, history_.back().j ^ 0xA5A5ULL << 24);
    GlobalCandidate cand;
    cand.fit_ok = f.ok;
    cand.m = f.m;
    cand.b = f.b;
    cand.slope = f.m;
    cand.end_teach = f.m * history_.back().k + f.b;
    cand.inlier_columns = f.ok ? f.inlier_columns : 0;
    cand.quality = f.score;
    report_.candidates.push_back(cand);
    if (!f.ok) return false;
    report_.best = report_.guess = 0;
    // Confidence = the fit's inlier column fraction. (Measured on the corridor and on derived dashcam repeats:
    // also demanding that the winner stand out from the best distinct runner-up kept correct answers back on the
    // aliased corridor and changed nothing on distinctive places; a wrong lock is caught by the trend's gate and
    // the re-search instead.)
    report_.confidence = static_cast<double>(f.inlier_columns) / static_cast<double>(E);
    report_.confident = report_.confidence >= g.min_confidence && static_cast<int>(E) >= g.min_columns;
    return report_.confident;
  }

  // (1) The place map C (teach image x recent repeat image), z-scored per repeat column.
  std::vector<float> C(static_cast<size_t>(n) * E, 0.0f);
  if (exhaustive) {
    evaluations += ensure(0, n, first);
    for (std::int64_t i = 0; i < n; ++i)
      for (size_t e = 0; e < E; ++e) C[static_cast<size_t>(i) * E + e] = s_of(history_[first + e], i);
  } else {
    coarse_map(first, C);
  }
  zscore_columns(C, n, E);
  // (1b) The camera frames' appearance beside the difference images: they fail in different places.
  if (g.appearance_weight > 0) {
    std::vector<float> A(static_cast<size_t>(n) * E, 0.0f);
    appearance_map(first, A);
    zscore_columns(A, n, E);
    for (size_t x = 0; x < C.size(); ++x) C[x] += static_cast<float>(g.appearance_weight) * A[x];
  }
  // (2) Line search: lines through (j_e, i_end - m*(j_last - j_e)).
  const double jl = history_.back().k;
  std::vector<double> end_score(n, -1e300), end_slope(n, 1.0);
  // The exhaustive map is searched over a fine grid of the allowed slopes (a line's far end moves by at most one
  // teach image from one to the next), the coarse one over the configured slopes.
  std::vector<double> slopes = g.slopes;
  if (exhaustive) {
    const double span = std::max(1.0, jl - history_[first].k);
    const int steps = std::clamp(static_cast<int>(std::ceil((p_.slope_max - p_.slope_min) * span)), 1, 256);
    slopes.clear();
    for (int q = 0; q <= steps; ++q) slopes.push_back(p_.slope_min + (p_.slope_max - p_.slope_min) * q / steps);
  }
  for (double m : slopes) {
    if (m < p_.slope_min || m > p_.slope_max) continue;
    for (std::int64_t ie = 0; ie < n; ++ie) {
      double sc = 0;
      for (size_t e = 0; e < E; ++e) {
        const std::int64_t i = std::llround(ie - m * (jl - history_[first + e].k));
        if (i >= 0 && i < n) sc += C[i * E + e];
      }
      sc /= E;
      if (sc > end_score[ie]) {
        end_score[ie] = sc;
        end_slope[ie] = m;
      }
    }
  }
  std::vector<std::int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return end_score[a] > end_score[b] || (end_score[a] == end_score[b] && a < b); });
  std::vector<std::int64_t> chosen;
  for (std::int64_t ie : order) {
    if (static_cast<int>(chosen.size()) >= g.candidates) break;
    if (end_score[ie] <= -1e299) break;
    bool near = false;
    for (auto c : chosen) near = near || std::abs(c - ie) < g.candidate_separation;
    if (!near) chosen.push_back(ie);
  }
  // The start-of-route assumption competes as a candidate of its own (unless one is already there).
  std::int64_t prior_ie = -1;
  if (std::isfinite(prior)) {
    prior_ie = std::clamp<std::int64_t>(std::llround(prior), 0, n - 1);
    bool near = false;
    for (auto c : chosen) near = near || std::abs(c - prior_ie) <= p_.inlier_distance;
    if (!near) chosen.push_back(prior_ie);
  }
  // (3) Verification with the full similarity in a band around each candidate line.
  double bg_sum = 0;
  size_t bg_n = 0;
  for (std::int64_t ie : chosen) {
    GlobalCandidate cand;
    cand.coarse_score = end_score[ie];
    cand.end_teach = static_cast<double>(ie);
    cand.slope = end_slope[ie];
    std::vector<std::int64_t> blo(E), bhi(E);
    for (size_t e = 0; e < E; ++e) {
      const double i = ie - cand.slope * (jl - history_[first + e].k);
      blo[e] = std::clamp<std::int64_t>(std::llround(i) - g.margin, 0, n);
      bhi[e] = std::clamp<std::int64_t>(std::llround(i) + g.margin + 1, 0, n);
    }
    // Compute the band cell by cell (ensure() works on rectangles; bands are narrow, so do per entry).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> todo;
    for (size_t e = 0; e < E; ++e)
      for (std::int64_t i = blo[e]; i < bhi[e]; ++i)
        if (!history_[first + e].s.count(static_cast<std::uint32_t>(i)))
          todo.emplace_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(first + e));
    compute_cells(todo);
    evaluations += todo.size();

    const Fit f = fit(points(0, 0, first, &blo, &bhi), history_.back().j ^ static_cast<std::uint64_t>(ie) << 20);
    cand.fit_ok = f.ok;
    // On the exhaustive map the searched line itself is the estimate (it is scored on the full similarity and the
    // appearance, where the band's refit sees the similarity alone); the refit verifies it.
    const bool refit = f.ok && !exhaustive;
    cand.m = refit ? f.m : cand.slope;
    cand.b = refit ? f.b : ie - cand.slope * jl;
    cand.inlier_columns = f.ok ? f.inlier_columns : 0;
    // Quality: mean over columns of the best S near the line, per aROI.
    double q = 0, arois = 0;
    for (size_t e = 0; e < E; ++e) {
      const Entry& en = history_[first + e];
      const double li = cand.m * en.k + cand.b;
      float bestv = 0;
      bool any = false;
      for (std::int64_t i = std::max<std::int64_t>(0, std::llround(li - p_.inlier_distance));
           i <= std::min<std::int64_t>(n - 1, std::llround(li + p_.inlier_distance)); ++i) {
        const float v = s_of(en, i);
        bestv = any ? std::max(bestv, v) : v;
        any = true;
      }
      q += bestv;
      arois += static_cast<double>(en.features.templates.size());
      for (std::int64_t i = blo[e]; i < bhi[e]; ++i) {
        bg_sum += s_of(en, i) / std::max<double>(1.0, static_cast<double>(en.features.templates.size()));
        ++bg_n;
      }
    }
    cand.quality = arois > 0 ? q / arois : 0.0;
    // Line score: mean over columns of the best place-map value near the line (appearance included).
    double ls = 0;
    for (size_t e = 0; e < E; ++e) {
      const double li = cand.m * history_[first + e].k + cand.b;
      float bestv = -std::numeric_limits<float>::max();
      for (std::int64_t i = std::max<std::int64_t>(0, std::llround(li - p_.inlier_distance));
           i <= std::min<std::int64_t>(n - 1, std::llround(li + p_.inlier_distance)); ++i)
        bestv = std::max(bestv, C[static_cast<size_t>(i) * E + e]);
      ls += bestv > -std::numeric_limits<float>::max() ? bestv : 0.0f;
    }
    cand.line_score = ls / static_cast<double>(E);
    if (prior_ie >= 0 && std::abs(ie - prior_ie) <= p_.inlier_distance && report_.prior < 0)
      report_.prior = static_cast<int>(report_.candidates.size());
    report_.candidates.push_back(cand);
  }
  if (report_.candidates.empty()) return false;
  report_.background = bg_n ? bg_sum / bg_n : 0.0;
  // Candidates are ranked by their mean best similarity per aROI along the verified line; on the exhaustive map,
  // which holds the full similarity everywhere, by the line score, which also weighs the appearance.
  const auto rank = [&](const GlobalCandidate& c) { return search_rank(c); };
  int best = -1, guess = -1;
  for (int k = 0; k < static_cast<int>(report_.candidates.size()); ++k) {
    if (report_.candidates[k].fit_ok && (best < 0 || rank(report_.candidates[k]) > rank(report_.candidates[best])))
      best = k;
    if (guess < 0 || rank(report_.candidates[k]) > rank(report_.candidates[guess])) guess = k;
  }
  report_.best = best;
  // A verified line beats an unverified one (a single image has no line to verify: its best place is the guess).
  // A guess must stand out from the background (of the verified bands; of the z-scored map: 0); blank images
  // give none.
  report_.guess = best >= 0 ? best : guess;
  if (report_.guess >= 0) {
    const GlobalCandidate& gc = report_.candidates[static_cast<size_t>(report_.guess)];
    if (!(exhaustive ? gc.coarse_score > 0 : gc.quality > report_.background)) report_.guess = -1;
  }
  if (best < 0) return false;
  if (exhaustive) {
    // Confidence = the fraction of the columns whose own strongest candidates (over the whole record) include one
    // on the winner's line. (Measured on the corridor and on derived dashcam repeats: also demanding that the
    // winner stand out from the best distinct runner-up kept correct answers back on the aliased corridor and
    // changed nothing on distinctive places; a wrong lock is caught by the trend's gate and the re-search.)
    const GlobalCandidate& bc = report_.candidates[static_cast<size_t>(best)];
    const std::vector<Point> pts = points(0, n, first, nullptr, nullptr);
    int cols = 0;
    for (size_t q = 0; q < pts.size();) {
      const int col = pts[q].col;
      bool on = false;
      for (; q < pts.size() && pts[q].col == col; ++q) on = on || std::abs(pts[q].i - (bc.m * pts[q].k + bc.b)) <= p_.inlier_distance;
      cols += on;
    }
    report_.confidence = static_cast<double>(cols) / static_cast<double>(E);
    // Or confirmed by the following images: the best line of min_columns searches in a row points at the same
    // place (each one's newest position within the inlier distance of the one before, carried along its slope).
    const double end = bc.m * jl + bc.b;
    const bool agrees = agree_streak_ > 0 && std::abs(end - (agree_end_ + agree_m_ * (jl - agree_k_))) <= p_.inlier_distance;
    agree_streak_ = agrees ? agree_streak_ + 1 : 1;
    agree_end_ = end;
    agree_m_ = bc.m;
    agree_k_ = jl;
    if (g.confirm_searches > 0 && agree_streak_ >= g.confirm_searches) report_.confidence = std::max(report_.confidence, g.min_confidence);
    report_.confident = report_.confidence >= g.min_confidence && static_cast<int>(E) >= g.min_columns;
    if (report_.confident) agree_streak_ = 0;  // a later re-search starts its own run
    return report_.confident;
  }
  const GlobalCandidate& bc = report_.candidates[best];
  double second = report_.background;
  for (int k = 0; k < static_cast<int>(report_.candidates.size()); ++k) {
    if (k == best) continue;
    const GlobalCandidate& c = report_.candidates[k];
    const double ce = c.m * jl + c.b, be = bc.m * jl + bc.b;
    if (std::abs(ce - be) < g.candidate_separation) continue;  // the same place found twice
    second = std::max(second, c.quality);
  }
  const double contrast = std::clamp((bc.quality - second) / std::max(bc.quality - report_.background, 1e-9), 0.0, 1.0);
  report_.confidence = contrast * static_cast<double>(bc.inlier_columns) / static_cast<double>(E);
  // Never confirmed on fewer images than min_columns: until then the best candidate is only a guess.
  report_.confident = report_.confidence >= g.min_confidence && static_cast<int>(E) >= g.min_columns;
  return report_.confident;
}

bool PairingTracker::exhaustive_search() const {
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());
  return p_.global.exhaustive_below > 0 && n <= p_.global.exhaustive_below;
}

double PairingTracker::search_rank(const GlobalCandidate& c) const { return exhaustive_search() ? c.coarse_score : c.quality; }

void PairingTracker::adopt_search_line() {
  const GlobalCandidate& bc = report_.candidates[static_cast<size_t>(report_.best)];
  m_ = bc.m;  // Eq. 3.12-3.13 bypassed for the initial trend (thesis section 3.2.3)
  b_ = bc.b;
}

// The start of route against the search just run with it as a candidate (report_.prior). It holds where the best
// place is the start and the search is confident; it is beaten by a confident place elsewhere, or where the evidence
// is against the start: the start scores no better than the background (the verified bands' mean; the z-scored
// map's 0) while the best place scores above it. A place elsewhere that merely scores higher than a start above the
// background does not beat it: the best of many places is biased upwards (measured on a derived repeat at a fifth
// of the teach's contrast: start 0.29 against background 0.22, a wrong best 0.82 a tenth of the route away; on
// part-way starts the start scored below the background, 0.62 against 0.65 and 0.51 against 0.54). Otherwise the
// check goes on with the next image.
PairingTracker::StartVerdict PairingTracker::judge_start(double prior, bool confident) const {
  const int top = report_.best >= 0 ? report_.best : report_.guess;
  if (top < 0) return StartVerdict::open;  // no evidence either way (blank images)
  const GlobalCandidate& t = report_.candidates[static_cast<size_t>(top)];
  const double at = t.m * history_.back().k + t.b;
  if (std::abs(at - prior) <= p_.inlier_distance) return confident ? StartVerdict::holds : StartVerdict::open;
  if (confident) return StartVerdict::beaten;
  if (report_.prior < 0) return StartVerdict::open;
  const double base = exhaustive_search() ? 0.0 : report_.background;
  const double best = search_rank(t), start = search_rank(report_.candidates[static_cast<size_t>(report_.prior)]);
  return start <= base && best > base ? StartVerdict::beaten : StartVerdict::open;
}

PairingResult PairingTracker::push(const DifferenceImage& repeat, const std::vector<Aroi>* arois) {
  if (repeat.image.type() != CV_8UC1 || repeat.image.cols != teach_->width() || repeat.image.rows != teach_->height())
    throw InputError("pairing: repeat J must be CV_8UC1 " + std::to_string(teach_->width()) + "x" +
                     std::to_string(teach_->height()) + " like the teach J's");
  const std::uint64_t j_raw = next_j_++;
  const std::int64_t n = static_cast<std::int64_t>(teach_->size());

  // Standstill: a J with little change, against the median of the recent moving ones. It says nothing about
  // where the robot is and does not advance it along the route: the last pairing is held.
  // Change = the sum of J (not its non-zero count: sensor noise on a standing camera marks scattered single
  // pixels over much of the image, motion marks whole cells).
  const double changed = cv::sum(repeat.image)[0];
  if (p_.standstill_fraction > 0 && energy_.size() >= 3) {
    std::vector<double> sorted(energy_.begin(), energy_.end());
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    if (changed < p_.standstill_fraction * sorted[sorted.size() / 2]) {
      observed_rate_ = std::numeric_limits<double>::quiet_NaN();  // a standing robot's speed says nothing of the next J
      PairingResult held = last_;
      held.rate_observed = false;
      held.repeat_index = j_raw;
      held.standing = true;
      held.fit_ok = false;
      held.evaluations = 0;
      held.global_search_ran = false;
      held.arois = 0;
      held.motion_index = static_cast<std::uint64_t>(next_k_);
      if (!held.localized) held.status = initialized_ ? held.status : PairingStatus::searching;
      last_ = held;
      return held;
    }
  }
  energy_.push_back(changed);
  while (energy_.size() > 15) energy_.pop_front();

  Entry en;
  en.j = j_raw;
  en.k = next_k_;
  next_k_ += 1;
  en.features = arois ? make_repeat_features(repeat.image, *arois, aroi_, sim_.kernel)
                      : make_repeat_features(repeat.image, aroi_, sim_.kernel);
  if (neighbourhood_dx_ != 0) move_neighbourhoods(en.features, neighbourhood_dx_);
  coarse_descriptor(repeat.image, en.coarse);
  en.appearance.resize(static_cast<size_t>(kAppearanceWidth) * kAppearanceHeight);
  appearance_descriptor(repeat.appearance, en.appearance.data());
  history_.push_back(std::move(en));
  while (history_.size() > static_cast<size_t>(p_.w_r)) history_.pop_front();

  PairingResult res;
  res.repeat_index = j_raw;
  res.motion_index = static_cast<std::uint64_t>(history_.back().k);
  res.arois = history_.back().features.templates.size();
  res.neighbourhood_dx = history_.back().features.neighbourhood_dx;
  const double k = history_.back().k;
  const bool kalman = p_.trend == TrendMode::kalman;

  if (kalman && initialized_) {
    // Predict one moving image ahead.
    const double dk = k - k_state_;
    x_ += v_ * dk;
    const double q = dk;
    pxx_ += 2 * dk * pxv_ + dk * dk * pvv_ + q * p_.position_noise * p_.position_noise;
    pxv_ += dk * pvv_;
    pvv_ += q * p_.rate_noise * p_.rate_noise;
    k_state_ = k;
    m_ = v_;
    b_ = x_ - v_ * k;
    // Odometry's rate: a measurement of the rate alone, gated like a fit.
    if (std::isfinite(observed_rate_)) {
      const double sd = p_.odometry_rate_sd * std::max(observed_rate_, p_.slope_min);
      res.rate_observed = kalman_update(0, 1, observed_rate_, sd * sd);
    }
  }
  observed_rate_ = std::numeric_limits<double>::quiet_NaN();

  // Start of route, first images: is the robot where the start assumes? (GlobalSearchParams::start_check)
  bool checked = false, check_confident = false;
  if (start_checking_ && static_cast<int>(history_.size()) <= p_.global.start_check) {
    const double prior = m_ * k + b_;
    res.global_search_ran = true;
    check_confident = global_search(res.evaluations, prior);
    const StartVerdict verdict = judge_start(prior, check_confident);
    if (verdict == StartVerdict::holds) start_checking_ = false;
    // The check's searches are not a re-search's agreement run (unless the search's course takes over).
    if (verdict != StartVerdict::beaten && (!start_checking_ || static_cast<int>(history_.size()) == p_.global.start_check))
      agree_streak_ = 0;
    if (verdict == StartVerdict::beaten) {
      // Hand over to the global search's course from this image on, as if it had started that way.
      start_checking_ = false;
      initialized_ = false;
      checked = true;
    }
  } else {
    start_checking_ = false;
  }

  bool searched = false;
  if (!initialized_) {
    // The search runs from the first image: before min_columns (or while not confident) its best candidate is
    // reported as a guess (an estimate for every image, as single-image place recognition gives), confirmed only
    // by a confident line over enough images.
    res.global_search_ran = searched = true;
    initialized_ = checked ? check_confident : global_search(res.evaluations);
    if (initialized_) adopt_search_line();
    res.confidence = report_.confidence;
    res.columns = static_cast<int>(history_.size());
    if (!initialized_) {
      res.status = PairingStatus::searching;
      if (report_.best >= 0) {
        res.m_fit = report_.candidates[report_.best].m;
        res.b_fit = report_.candidates[report_.best].b;
      }
      if (report_.guess < 0 || !p_.global.report_guess) {
        last_ = res;
        return res;
      }
      const GlobalCandidate& g = report_.candidates[static_cast<size_t>(report_.guess)];
      m_ = g.m;
      b_ = g.b;
      res.guess = true;
    }
  }
  if (searched) {
    // A guess is reported below like a pairing, with status searching; the trend state stays uninitialised.
    if (!res.guess) {
      res.status = PairingStatus::tracking;
      res.fit_ok = true;
      res.m_fit = m_;
      res.b_fit = b_;
      res.inlier_columns = report_.candidates[report_.best].inlier_columns;
      // The found line is a position, but its rate from a few images is rough (a teach image of error at both
      // ends of the span): confirmed by the next fits.
      set_state(m_ * k + b_, m_, 1.0, initial_rate_variance(), 0.0);
      unsupported_ = 0;
    }
  } else if (static_cast<int>(history_.size()) < p_.min_columns) {
    res.status = PairingStatus::warming_up;
    res.confidence = kalman ? 0.0 : res.confidence;
    if (kalman && p_.warm_up_min_z > 0) warm_up_step(res);
  } else {
    const auto [lo, hi] = window_for(m_ * k + b_);
    res.evaluations += ensure(lo, hi, 0);
    const std::vector<Point> pts = points(lo, hi, 0, nullptr, nullptr);
    const Fit f = fit(pts, res.repeat_index);
    res.columns = static_cast<int>(history_.size());
    res.fit_ok = f.ok;
    res.m_fit = f.m;
    res.b_fit = f.b;
    res.inlier_columns = f.ok ? f.inlier_columns : 0;
    const double inlier_fraction = static_cast<double>(res.inlier_columns) / res.columns;
    const bool consensus = f.ok && f.inlier_columns >= 2 && inlier_fraction >= p_.min_inlier_fraction;
    if (!kalman) {
      res.confidence = inlier_fraction;
      if (consensus) {
        m_ = p_.lambda * m_ + (1.0 - p_.lambda) * f.m;
        b_ = p_.lambda * b_ + (1.0 - p_.lambda) * f.b;
        res.status = PairingStatus::tracking;
      } else {
        res.status = PairingStatus::lost;  // keep (m, b): extrapolate the previous trend
      }
    } else {
      if (consensus) {
        kalman_step(f, pts, res.columns, res);
      } else {
        res.status = PairingStatus::lost;
        rejected_.clear();
      }
      res.confidence = support(pts, m_, b_);
      // Tracking but hardly supported (the evidence faded) is not tracking.
      if (res.status == PairingStatus::tracking && res.confidence < 0.25) res.status = PairingStatus::uncertain;
      unsupported_ = res.status == PairingStatus::tracking ? 0 : unsupported_ + 1;
      // Lost or contradicted for a while: the true place may lie outside the window. Search the whole record.
      if (p_.relocalize_after > 0 && unsupported_ >= p_.relocalize_after && !searched) {
        res.global_search_ran = true;
        if (global_search(res.evaluations)) {
          adopt_search_line();
          set_state(m_ * k + b_, m_, 1.0, initial_rate_variance(), 0.0);
          res.status = PairingStatus::tracking;
          res.confidence = report_.confidence;
          rejected_.clear();
          unsupported_ = 0;
        } else {
          unsupported_ = p_.relocalize_after / 2;  // try again in a few images, not every image
        }
      }
    }
  }
  res.lost = res.status == PairingStatus::lost;
  res.localized = true;
  res.m = m_;
  res.b = b_;
  res.predicted = m_ * k + b_;
  res.teach_index = std::clamp<std::int64_t>(std::llround(res.predicted), 0, n - 1);
  res.teach = teach_->info(static_cast<size_t>(res.teach_index));
  // For a guess too: a yawed robot's search needs its neighbourhoods moved before it can confirm a place (without
  // this, global search on the derived shift-10 / shift-15 repeats falls from 1.00 to 0.27-0.86 within 5 frames).
  if (p_.follow_heading) follow_heading(repeat.image, res);
  // Similarity column of the current repeat image over the window around the (new) prediction.
  const auto [lo, hi] = window_for(res.predicted);
  res.evaluations += ensure(lo, hi, history_.size() - 1);
  res.window_first = lo;
  res.similarity.resize(static_cast<size_t>(hi - lo));
  for (std::int64_t i = lo; i < hi; ++i) res.similarity[i - lo] = s_of(history_.back(), i);
  report_evidence(repeat.image, res);
  last_ = res;
  return res;
}

// How much of the paired teach J's change this J shows. Next to nothing (a view the contrast match could not
// restore, most of it covered) is weak evidence whatever the fit says: said in the status and the confidence,
// after every decision of this step, which are made as before.
void PairingTracker::report_evidence(const cv::Mat& repeat, PairingResult& res) const {
  const auto teach_changed = res.teach.nonzero;
  if (teach_changed == 0) return;  // a teach J without change: nothing to compare with
  res.evidence = static_cast<double>(cv::countNonZero(repeat)) / static_cast<double>(teach_changed);
  if (p_.weak_evidence <= 0.0 || res.evidence >= p_.weak_evidence) return;
  res.weak_evidence = true;
  res.confidence *= res.evidence / p_.weak_evidence;
  if (res.status == PairingStatus::tracking) res.status = PairingStatus::uncertain;
}

// The heading from the newest pairs: the peak of their summed Eq. 3.15 likelihoods. Where it lies outside the inner
// half of +-beta (within it the neighbourhood already holds the match, Eq. 3.6 as written), the next J's
// neighbourhoods are centred on it — but only if the aROIs agree: this J's S at its paired teach image must be
// higher with the neighbourhoods there than where they are. The shift likelihood alone is not enough: without a
// common shift (the corridor's fisheye views from two lateral offsets; a turning robot's J's) its peak lies
// anywhere, and following it would only take the neighbourhoods away from the matches.
void PairingTracker::follow_heading(const cv::Mat& repeat, PairingResult& res) {
  const auto ti = static_cast<size_t>(res.teach_index);
  res.shift_likelihood = shift_likelihood(teach_->image(ti), repeat, p_.heading_w_c);
  res.shift_likelihood_w_c = p_.heading_w_c;
  heading_.push_back(res.shift_likelihood);
  while (heading_.size() > static_cast<size_t>(p_.heading_images)) heading_.pop_front();
  std::vector<float> sum(res.shift_likelihood.size(), 0.0f);
  for (const auto& v : heading_)
    for (size_t q = 0; q < sum.size(); ++q) sum[q] += v[q];
  const int max_shift = static_cast<int>(sum.size() / 2);
  const int h = static_cast<int>(std::max_element(sum.begin(), sum.end()) - sum.begin()) - max_shift;
  const int candidate = 2 * std::abs(h) > sim_.beta ? -h : 0;
  Entry& e = history_.back();
  neighbourhood_dx_ = e.features.neighbourhood_dx;
  if (candidate == neighbourhood_dx_) return;
  res.evaluations += ensure(res.teach_index, res.teach_index + 1, history_.size() - 1);
  RepeatFeatures moved = e.features;
  move_neighbourhoods(moved, candidate);
  ++res.evaluations;
  if (similarity(*cache_.get(ti), moved, sim_.border, sim_.kernel) > s_of(e, res.teach_index)) neighbourhood_dx_ = candidate;
}

// One Kalman update with a measurement z (variance r) of a * position + b * rate: a position (1, 0) from the
// fits, a rate (0, 1) from odometry. False (state unchanged) when z lies outside the gate. P' = (I - K H) P, written
// so that a = 1, b = 0 computes exactly the position update's own terms.
bool PairingTracker::kalman_update(double a, double b, double z, double r) {
  const double s = a * a * pxx_ + 2 * a * b * pxv_ + b * b * pvv_ + r;
  const double y = z - (a * x_ + b * v_);
  if (y * y / s > p_.gate) return false;
  const double kx = (a * pxx_ + b * pxv_) / s, kv = (a * pxv_ + b * pvv_) / s;
  x_ += kx * y;
  v_ += kv * y;
  const double nxx = (1 - kx * a) * pxx_ - kx * b * pxv_, nxv = (1 - kx * a) * pxv_ - kx * b * pvv_,
               nvv = (1 - kv * b) * pvv_ - kv * a * pxv_;
  pxx_ = nxx;
  pxv_ = nxv;
  pvv_ = nvv;
  v_ = std::clamp(v_, p_.slope_min, p_.slope_max);
  m_ = v_;
  b_ = x_ - v_ * k_state_;
  return true;
}

// Before min_columns there is no line to fit, but at the start of the route the position is known, so the newest
// column's strongest peak near the prediction already tells the rate: a repeat at twice the teach speed is seen
// at its first images, not after the first fit (measured: dashcam 2x, the 2nd image was 10 frames behind).
void PairingTracker::warm_up_step(PairingResult& res) {
  const auto [lo, hi] = window_for(x_);
  res.evaluations += ensure(lo, hi, history_.size() - 1);
  const std::vector<Point> pts = points(lo, hi, history_.size() - 1, nullptr, nullptr);
  const Point* best = nullptr;
  for (const Point& q : pts)
    if (q.w >= p_.warm_up_min_z && (!best || q.w > best->w)) best = &q;
  // One column: a teach image of spread on top of the peak's own quantisation.
  if (best) res.fit_ok = kalman_update(1, 0, refine_peak(history_.back(), best->i), 1.0);
}

// One Kalman update with the fit as a measurement of (position at the newest column, rate).
void PairingTracker::kalman_step(const Fit& f, const std::vector<Point>& pts, int columns, PairingResult& res) {
  const double k = k_state_;
  double zx = f.m * k + f.b;
  const double zv = f.m;
  // The fit's line lags behind an accelerating robot (its older columns pull it back). Where the newest column
  // has a candidate on the line (within the inlier distance), that candidate is the position measurement.
  if (p_.newest_position) {
    const double line = zx;
    double best = p_.inlier_distance + 1e-9;
    for (const Point& q : pts)
      if (q.col == static_cast<int>(history_.size()) - 1 && std::abs(q.i - line) < best) {
        best = std::abs(q.i - line);
        zx = q.i;
      }
    // The peak lies between teach images as often as on one: a parabola through the peak and its neighbours
    // places it (half a teach image of quantisation is 2.5 camera frames at tau 5, half the tolerance).
    if (best <= p_.inlier_distance) zx = refine_peak(history_.back(), zx);
  }
  // The measurement is the position alone, with the variance of the fit's residuals (at least half a teach image
  // of quantisation) inflated by the columns that do not support it. The fit's slope is not fed in: over its
  // window it lags behind a robot that speeds up or slows down, while the positions alone let the filter's rate
  // follow within a few images (rate_noise). The slope serves the switch below, where a new state starts.
  const double n = std::max(2, f.inlier_columns);
  const double r = std::max(f.sigma2, 0.25) * static_cast<double>(columns) / n;
  const double var_m = std::max(f.sigma2, 0.25) / std::max(f.skk, 1.0);
  if (kalman_update(1, 0, zx, r)) {
    rejected_.clear();
    res.status = PairingStatus::tracking;
    return;
  }
  // Rejected: the trend is kept for now. A run of rejected fits that agree with each other is a real change.
  rejected_.push_back({k, zx, zv});
  res.status = PairingStatus::uncertain;
  if (static_cast<int>(rejected_.size()) < p_.switch_after) return;
  const size_t first = rejected_.size() - static_cast<size_t>(p_.switch_after);
  bool agree = true;
  for (size_t q = first; q < rejected_.size(); ++q) {
    const double at_k = rejected_[q].x + rejected_[q].v * (k - rejected_[q].k);
    agree = agree && std::abs(at_k - zx) <= 2 * p_.inlier_distance && std::abs(rejected_[q].v - zv) <= 0.5;
  }
  // Consecutive fits share most of their columns, so agreeing with each other is weak evidence by itself: the new
  // line must also be supported by enough columns, and clearly better than the trend it replaces.
  const double new_support = support(pts, f.m, f.b), old_support = support(pts, m_, b_);
  const int min_inliers = std::min(6, std::max(2, p_.w_r / 2));
  if (!agree || f.inlier_columns < min_inliers || new_support < std::max(0.5, old_support + 0.25)) return;
  set_state(zx, zv, 4 * r, 4 * var_m + 0.01, 0.0);
  rejected_.clear();
  res.status = PairingStatus::tracking;
}

}  // namespace dich
