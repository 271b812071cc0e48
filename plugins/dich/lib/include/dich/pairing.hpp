// Image pairing (thesis section 3.2.3, Eq. 3.9-3.14): similarity map over a teach window x the last w_r
// repeat images, robust trend fit, lambda smoothing, and the initial trend (start of route or global search).
//
// Indices: j counts repeat J's pushed since construction/reset (0, 1, ...), i counts teach J's, and the motion
// index k counts the repeat J's taken as made while moving (a J with almost no change is the robot standing
// still: it holds the pairing and is not evidence of motion). The trend is p(k) = m*k + b in those units
// (k = j while the robot never stood); the paired teach image is round(p(k)) clamped to the record.
//
// Trend (default, TrendMode::kalman): a Kalman filter over (position, rate) along the route. Each step predicts
// one image ahead; the immediate fit (age-weighted, so recent columns dominate) is a measurement of both with the
// covariance of its own least-squares residuals, inflated by its lack of support. A fit outside the gate is
// rejected (status "uncertain"); a run of switch_after rejected fits that agree with each other replaces the
// state (a real change of speed, or a wrong lock) — the evidence wins within a few images, one stray fit never
// does. Confidence = the age-weighted fraction of recent columns that support the reported trend line, so it
// falls as soon as the evidence leaves the trend. TrendMode::lambda_blend is Eq. 3.12-3.13 as written.
//
// Trend fit: every repeat column contributes its candidates_per_column strongest local maxima (weight = the
// column z-score, positive only). Seeded RANSAC draws two candidates from different columns (all pairs are
// enumerated instead when there are fewer pairs than iterations, which is the same search, exhausted); a
// hypothesis scores the summed weight of its best inlier per column; the winner is refitted by weighted least
// squares on its inliers (twice, re-selecting inliers). No consensus (too few inlier columns) = "lost": the
// previous trend is kept and extrapolated, never reset.
//
// Global search (kidnapped robot), coarse to fine: (1) every teach image's 32x24 block-sum descriptor is
// correlated with each recent repeat image's, allowing small horizontal shifts; (2) lines of the configured
// slopes ending at every teach position are scored on that coarse map; (3) the best few, after non-maximum
// suppression, are verified with the full aROI similarity in a narrow band around each line and refitted.
// Confidence = inlier fraction x how far the winner stands out from the best distinct runner-up, relative to
// the background similarity; below min_confidence the result is "searching" and the search runs again with
// the next repeat image.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <unordered_map>
#include <vector>

#include "dich/difference_image.hpp"
#include "dich/params.hpp"
#include "dich/similarity.hpp"
#include "dich/teach_memory.hpp"

namespace dich {

enum class PairingStatus {
  warming_up,  ///< fewer than min_columns repeat images: the initial trend is used as is.
  searching,   ///< global search not (yet) confident: no confirmed pairing (its best candidate is a guess).
  tracking,    ///< the last fit reached consensus and agrees with the trend.
  lost,        ///< the last fit had no consensus: the previous trend is extrapolated.
  uncertain,   ///< the last fit reached consensus but disagrees with the trend (kalman): the trend is kept
               ///< for now, and replaced if the evidence stays consistent.
};

const char* to_string(PairingStatus s);

struct PairingResult {
  std::uint64_t repeat_index = 0;      ///< j
  PairingStatus status = PairingStatus::warming_up;
  bool localized = false;              ///< a pairing exists (false while searching without a candidate)
  bool guess = false;                  ///< searching: the global search's best candidate so far, not confirmed —
                                       ///< an estimate to show and score, never to steer by
  bool lost = false;                   ///< status == lost
  bool standing = false;               ///< this J showed (almost) no change: the robot stands, pairing held
  std::uint64_t motion_index = 0;      ///< k: repeat J's taken as made while moving, before this one
  std::int64_t teach_index = -1;       ///< p(j) rounded and clamped; -1 when !localized
  TeachImageInfo teach;                ///< frames/stamps of the paired teach J (when localized)
  double predicted = 0.0;              ///< m*j + b before rounding
  double m = 1.0, b = 0.0;             ///< smoothed trend (Eq. 3.12-3.13)
  bool fit_ok = false;                 ///< an immediate trend was fitted this step
  double m_fit = 0.0, b_fit = 0.0;     ///< immediate trend l_h
  double confidence = 0.0;             ///< kalman: support of the reported trend (see above); lambda_blend: inlier
                                       ///< column fraction of the fit; global search: its confidence
  int columns = 0;                     ///< repeat columns in the map
  int inlier_columns = 0;              ///< columns with an inlier of the fitted trend
  std::int64_t window_first = 0;       ///< teach index of similarity[0]
  std::vector<float> similarity;       ///< S(i, j) for i = window_first ... (current repeat column)
  size_t arois = 0;                    ///< aROIs of the current repeat J
  size_t evaluations = 0;              ///< S(i, j) computed this step (the rest came from the cache)
  bool global_search_ran = false;      ///< a global search ran this step
  bool rate_observed = false;          ///< observe_rate()'s evidence updated the trend's rate this step
  int neighbourhood_dx = 0;            ///< follow_heading: teach columns this J's aROI neighbourhoods were moved by
  /// Changed pixels of this J over those of its paired teach J (when localized and moving; else 0): how much of
  /// the teach's evidence the repeat's view still shows. Below PairingParams::weak_evidence the status is at best
  /// uncertain and the confidence scaled down (weak_evidence is then true).
  double evidence = 0.0;
  bool weak_evidence = false;
  /// follow_heading: Eq. 3.15 likelihood of (paired teach J, this J) with w_c = shift_likelihood_w_c, when localized
  /// and moving (else empty) — the dich.shift stage's own first step, handed on so it is computed once.
  std::vector<float> shift_likelihood;
  int shift_likelihood_w_c = 0;
};

/// One candidate of the last global search (for inspection and tests).
struct GlobalCandidate {
  double coarse_score = 0.0;  ///< mean coarse z-score along the line
  double end_teach = 0.0;     ///< teach index of the line at the newest repeat image
  double slope = 0.0;
  double quality = 0.0;       ///< mean best NCC per aROI along the verified line
  double line_score = 0.0;    ///< mean best place-map z-score along the verified line (appearance included)
  bool fit_ok = false;
  double m = 0.0, b = 0.0;    ///< refitted line
  int inlier_columns = 0;
};

struct GlobalSearchReport {
  bool ran = false;
  bool confident = false;
  double confidence = 0.0;
  double background = 0.0;  ///< mean S per aROI over the verified bands
  std::vector<GlobalCandidate> candidates;  ///< in coarse order; best = index `best`
  int best = -1;
  int guess = -1;  ///< best candidate by quality even when not verified or not confident (the reported guess)
  int prior = -1;  ///< the candidate standing for the start-of-route assumption (start check), else -1
};

class PairingTracker {
 public:
  /// Throws ParameterError on invalid parameters, InputError if the teach memory is empty or its J size differs
  /// from what the parameters allow.
  PairingTracker(std::shared_ptr<const TeachMemory> teach, const AroiParams& aroi, const SimilarityParams& sim,
                 const PairingParams& pairing);

  /// Adds repeat J'_j (j = number of previous pushes) and returns its pairing. Throws InputError if the J's
  /// size differs from the teach J's. arois: its aROIs when already selected with this tracker's AroiParams
  /// (select_arois), else they are selected here.
  PairingResult push(const DifferenceImage& repeat, const std::vector<Aroi>* arois = nullptr);

  /// Evidence of the rate from outside the images, for the next push: the repeat's progress along the route per
  /// repeat image in teach images (odometry: the repeat's distance per J over the teach's at its place). kalman:
  /// a measurement of the trend's rate with standard deviation odometry_rate_sd x rate, gated like the fits
  /// (evidence that disagrees with a well-established rate is not used); ignored by the lambda blend, before
  /// the trend exists, and for a J that shows no motion.
  void observe_rate(double rate);

  /// Forget the repeat stream (trend back to the initial mode).
  void reset();

  const GlobalSearchReport& last_global_search() const { return report_; }
  const TeachMemory& teach() const { return *teach_; }
  /// Features of the newest repeat J (valid after a push).
  const RepeatFeatures& current_features() const;

 private:
  struct Entry {
    std::uint64_t j = 0;
    double k = 0;  // motion index
    RepeatFeatures features;
    std::vector<float> coarse;
    std::vector<float> appearance;  // standardised thumbnail of its newest camera frame (all 0: none)
    std::unordered_map<std::uint32_t, float> s;  // teach index -> S(i, j)
  };
  struct Fit {
    bool ok = false;
    double m = 0, b = 0;
    int inlier_columns = 0;
    double score = 0;
    // Least-squares statistics of the final inliers (residuals age-weighted): the measurement covariance of the Kalman trend.
    double sigma2 = 0, k_mean = 0, skk = 0;
  };
  struct Point {
    double k, i, w;
    int col;
  };

  size_t ensure(std::int64_t lo, std::int64_t hi, size_t first_entry);  // compute missing S, returns count
  void compute_cells(std::vector<std::pair<std::uint32_t, std::uint32_t>>& todo);  // (teach i, entry) cells
  float s_of(const Entry& e, std::int64_t i) const;
  /// Sub-image position of a column's peak at teach index i (parabola through i-1, i, i+1 where computed).
  double refine_peak(const Entry& e, double i) const;
  bool kalman_update(double a, double b, double z, double r);
  double initial_rate_variance() const;
  void warm_up_step(PairingResult& res);
  std::vector<Point> points(std::int64_t lo, std::int64_t hi, size_t first_entry, const std::vector<std::int64_t>* band_lo,
                            const std::vector<std::int64_t>* band_hi) const;
  Fit fit(const std::vector<Point>& pts, std::uint64_t salt) const;
  double age_weight(double k) const;
  double support(const std::vector<Point>& pts, double m, double b) const;
  void kalman_step(const Fit& f, const std::vector<Point>& pts, int columns, PairingResult& res);
  void set_state(double x, double v, double pxx, double pvv, double pxv);
  /// prior: where the start-of-route trend places the newest image (teach images), searched as a candidate of
  /// its own (report_.prior); NaN = no prior.
  bool global_search(size_t& evaluations, double prior = std::numeric_limits<double>::quiet_NaN());
  /// Start of route: whether the search (just run with the prior) contradicts the start, or confirms it.
  enum class StartVerdict { open, holds, beaten };
  StartVerdict judge_start(double prior, bool confident) const;
  bool exhaustive_search() const;  // a short record, searched on the full similarity (exhaustive_below)
  double search_rank(const GlobalCandidate& c) const;  // what the search ranks its candidates by
  void adopt_search_line();  // the trend from the confident search's best line (the search itself leaves it alone)
  /// follow_heading: measure this J's shift against its paired teach J into res and set the neighbourhood offset
  /// of the next J from the recent ones.
  void follow_heading(const cv::Mat& repeat, PairingResult& res);
  /// Sets res.evidence (and weak_evidence, the status and confidence it lowers) from this J and its paired one.
  void report_evidence(const cv::Mat& repeat, PairingResult& res) const;
  void coarse_map(size_t first, std::vector<float>& C) const;
  void appearance_map(size_t first, std::vector<float>& A) const;
  static void zscore_columns(std::vector<float>& M, std::int64_t n, size_t E);
  std::pair<std::int64_t, std::int64_t> window_for(double centre) const;

  std::shared_ptr<const TeachMemory> teach_;
  AroiParams aroi_;
  SimilarityParams sim_;
  PairingParams p_;
  TeachFeatureCache cache_;
  std::deque<Entry> history_;
  std::uint64_t next_j_ = 0;
  bool initialized_ = false;  // a trend exists (start_of_route: always)
  bool start_checking_ = false;  // start of route: the start is still being checked against the whole record
  double m_ = 1.0, b_ = 0.0;  // the trend in motion-index units (kalman: derived from the state)
  // Kalman state at motion index k_state_: position x_, rate v_, covariance P.
  double k_state_ = 0, x_ = 0, v_ = 1, pxx_ = 1, pvv_ = 0.25, pxv_ = 0;
  struct Rejected {
    double k, x, v;
  };
  std::vector<Rejected> rejected_;  // the current run of rejected fits
  int unsupported_ = 0;             // images in a row without a supported trend
  // The exhaustive search's agreement run: searches in a row whose best line points at the same place.
  int agree_streak_ = 0;
  double agree_end_ = 0, agree_m_ = 1, agree_k_ = 0;
  double next_k_ = 0;
  std::deque<double> energy_;         // change (sum of J) of the recent moving J's
  double observed_rate_ = std::numeric_limits<double>::quiet_NaN();  // observe_rate() for the next push
  std::deque<std::vector<float>> heading_;  // follow_heading: the newest pairs' shift likelihoods
  int neighbourhood_dx_ = 0;                // follow_heading: offset of the next J's aROI neighbourhoods
  PairingResult last_;                // the result held while standing
  GlobalSearchReport report_;
};

}  // namespace dich
