// Parameters of the DICH algorithms, one struct per component. Defaults are thesis Table 5.1 where the
// thesis gives a value, otherwise the choice documented in plugins/dich/README.md.
//
// Conventions fixed once for the whole library (tested in tests/):
//  * Frame <-> J indexing: non-overlapping accumulation. J_k sums the tau thresholded maps of camera frames
//    tau*k ... tau*k+tau (tau+1 frames, tau consecutive differences). Every J carries its index k and the
//    first/last camera frame numbers and timestamps. "Teach index"/"repeat index" always count J's.
//  * Shift sign and unit: positive h = repeat image content lies to the RIGHT of the teach content, in pixels
//    of the 256-wide J (DifferenceParams::width). Convert camera-pixel values with width/camera_width.
//  * Teach window: w_t teach images centred on the predicted pairing p(j) = m*j + b, moved inside the record
//    when it would stick out (truncated only when the record is shorter than w_t).
//  * Neighbourhood: rows u-beta ... u+l+beta-1 (and the same for columns) around an aROI at (u, v), i.e. the
//    (l+2*beta)^2 square of Eq. 3.6 without its typo. See BorderMode for how a clipped one is scored.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace dich {

/// Base of every exception thrown by dich_algo.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
/// A parameter struct failed validate(); the message names the field, the rule and the value.
class ParameterError : public Error {
 public:
  using Error::Error;
};
/// Bad input data (wrong image type, size change mid-stream, missing file...).
class InputError : public Error {
 public:
  using Error::Error;
};

/// Size of DifferenceImage::appearance, the thumbnail of a J's newest camera frame used by the global search
/// (whatever the camera's aspect ratio: both runs come from the same camera).
inline constexpr int kAppearanceWidth = 16;
inline constexpr int kAppearanceHeight = 12;

/// How a luminance change is turned into a thresholded map (Eq. 3.1-3.2).
enum class LogRatioMode {
  absolute,      ///< |log(c+I_t) - log(c+I_{t-1})| > delta: brightening and darkening both count (2016 code).
  signed_ratio,  ///< log((c+I_t)/(c+I_{t-1})) > delta: only brightening counts (thesis Eq. 3.1 as written).
};

/// Where the per-pixel threshold is applied (the thesis leaves it open).
enum class ThresholdAt {
  camera_area_sum,  ///< threshold at camera resolution, then area-sum the maps down to J size (no aliasing).
  j_resolution,     ///< area-downscale the luminance to J size first, then difference and threshold there.
};

struct DifferenceParams {
  /// Eq. 3.2 threshold on the log luminance ratio (0.1 = a change of about 10 %).
  double delta = 0.1;
  /// Eq. 3.3 number of thresholded maps (consecutive camera-frame differences) summed into one J.
  int tau = 5;
  /// n_J: width of J in pixels (the shift unit).
  int width = 256;
  /// m_J: height of J in pixels.
  int height = 192;
  /// Eq. 3.1 variant: absolute log difference [default] or signed log ratio (thesis).
  LogRatioMode mode = LogRatioMode::absolute;
  /// c in log(c + I): keeps the log finite for black pixels (1 = log(1+I) of the 2016 code; 0 = plain log,
  /// with I = 0 read as 0.5).
  double log_offset = 1.0;
  /// Threshold at camera resolution then area-sum down [default], or difference at J resolution.
  ThresholdAt threshold_at = ThresholdAt::camera_area_sum;
  /// camera_area_sum only: J gains round(area_levels * changed fraction of the cell) per map; 0 = automatic
  /// (round(camera pixels per J cell), clamped to 1 ... 255/tau), so J stays small integers that fit 8 bits.
  int area_levels = 0;
  /// Standard deviation (camera pixels) of a Gaussian pre-blur of the luminance before differencing; 0 = none
  /// [default]. Against JPEG block artefacts and pixel noise of small compressed frames (corridor preset: 1.0),
  /// which otherwise mark most textured pixels as changed.
  double blur_sigma = 0.0;
  /// Contrast normalisation: each camera frame's luminance is mapped affinely to this standard deviation about
  /// its own mean (clamped to 0..255) before differencing, so that J does not depend on the scene's contrast (a
  /// dim, hazy or overexposed repeat against a well-lit teach: Eq. 5.1 is undone exactly); 0 = off (thesis).
  double contrast_sd = 0.0;

  /// Throws ParameterError naming the first invalid field.
  void validate() const;
  /// Canonical "name=value;..." text of every field; part of the teach cache key.
  std::string describe() const;
};

/// Relative contrast match of a repeat against its teach (issue 11, "contrast 0.8"). Only the repeat's difference
/// images use it (DifferenceImageBuilder::match_contrast), with the teach's contrast: the median relative contrast
/// (luminance sd / (mean + log_offset), relative_contrast()) of its camera frames (TeachMemory::contrast()). A gain
/// (a darker or brighter repeat) leaves that contrast, like the log ratio of Eq. 3.1, as it is; Eq. 5.1 lowers it.
/// The match acts only when the repeat is of clearly lower contrast than the teach: while the median relative
/// contrast of the last `frames` repeat frames is below ratio x the teach's, every frame of a difference image is
/// stretched about its own mean by min(the teach's / the repeat's, max_gain), which undoes Eq. 5.1 (a dim or hazy
/// repeat). Otherwise the frames are left exactly as they are: a repeat of about the teach's contrast gives
/// bit-identical difference images. Unlike DifferenceParams::contrast_sd (an absolute target, teach and repeat
/// alike), it never touches the teach, nor a repeat that is naturally of low contrast where the teach is too.
struct ContrastMatchParams {
  /// On [default] or off (thesis). On by measurement (docs/accuracy.md): on the accuracy matrix it changes only
  /// the two contrast-0.8 repeats (simulator 0.717 / 0.650 -> 1.000 / 1.000 within 5 frames, dashcam 1.000 / 0.955
  /// -> 1.000 / 1.000); the other 56 cases give identical figures.
  bool enabled = true;
  /// Act only while the repeat's smoothed contrast is below this fraction of the teach's (0 < ratio <= 1).
  /// Measured (repeat's median over 25 frames / teach's median): repeats of the teach's contrast 0.60 - 1.39 (the
  /// simulator's route starts in its least contrasted part, at 0.60 - 0.66; the dashcam 0.96 - 1.04, the corridor
  /// 0.95 - 1.25, a gain of 0.7 the same as none); Eq. 5.1 at c = 0.8 0.13 - 0.27. 0.5 keeps clear of both.
  double ratio = 0.5;
  /// Largest stretch factor (>= 1): bounds the noise a very dark repeat is amplified by.
  double max_gain = 8.0;
  /// The repeat's contrast is the median over this many most recent camera frames, so that one dark or flat frame
  /// does not switch the stretch on or off.
  int frames = 25;

  /// Throws ParameterError naming the first invalid field.
  void validate() const;
};

struct AroiParams {
  /// Eq. 3.4 interest point padding alpha; aROI side l = 2*alpha + 1 (12 -> 25).
  int alpha = 12;
  /// Keep at most this many aROIs per repeat J, most salient first (0 = no cap, thesis) [30, 2016 code].
  int max_count = 30;
  /// Keep only aROIs whose saliency >= cutoff * maximum saliency (0 = every positive one, thesis) [0.02].
  double cutoff = 0.02;

  int side() const { return 2 * alpha + 1; }
  void validate() const;
};

/// How an aROI neighbourhood that sticks out of the teach image is scored.
enum class BorderMode {
  /// Pixels outside the teach J read as 0 ("no change seen there"): every aROI is searched over the same
  /// symmetric (2*beta+1)^2 offsets, so scores near the border are neither one-sided nor biased [default].
  zero_pad,
  /// Only offsets whose window lies fully inside the teach J are searched (the search shrinks at borders but
  /// stays centred on the aROI, unlike the 2016 code's inward clamping which made it one-sided).
  clip,
};

/// Which implementation computes the aROI cross terms. All give the same S: the integer kernels are exact, and
/// the float one is exact too while sums stay below 2^24 (J values <= 127 and l <= 63 guarantee that).
enum class NccKernel {
  automatic,  ///< the fastest one this CPU supports [default]: x86-64: int8 AVX-512 VNNI, else AVX-VNNI, else AVX2,
              ///< else float; AArch64: int8 NEON dot product, else float (NEON)
  float_simd, ///< sparse template x float SIMD rows (portable; also used when a J value exceeds 127)
  avx2,       ///< int8 quads with AVX2 maddubs/madd (falls back to float_simd without AVX2)
  vnni512,    ///< int8 with AVX-512 VNNI vpdpbusd + VBMI byte permutes (falls back to avxvnni without them)
  avxvnni,    ///< int8 with 256-bit AVX-VNNI vpdpbusd, laptops without AVX-512 (falls back to avx2 without it)
  neon_dotprod,  ///< AArch64: int8 with the Armv8.2 dot product UDOT (Raspberry Pi 5, Jetson Orin; falls back to
                 ///< float_simd without it, e.g. Pi 4). Each x86 kernel falls back to float_simd on AArch64, and
                 ///< this one on x86-64.
};

struct SimilarityParams {
  /// Eq. 3.6 neighbourhood padding beta: offsets -beta ... +beta in both directions are searched.
  int beta = 12;
  /// Scoring of neighbourhoods that cross the teach image border.
  BorderMode border = BorderMode::zero_pad;
  /// Teach feature cache capacity (teach images kept prepared, ~1.2 MB each); 0 = automatic (w_t + 32).
  int teach_cache_images = 0;
  /// Cross-term implementation (tests pin one to compare them).
  NccKernel kernel = NccKernel::automatic;

  void validate() const;
};

/// How the first pairing trend is obtained.
enum class InitialMode {
  start_of_route,  ///< start at m = initial_slope, b = initial_intercept (2016 code: 1, 0).
  global_search,   ///< search the whole teach record (kidnapped robot, thesis section 3.2.3).
};

struct GlobalSearchParams {
  /// Repeat images needed before a global search may confirm a place (at most PairingParams::w_r are used).
  /// Three: the place is usually distinctive by then, and a wrong answer is caught by the trend's gate and
  /// searched again (the thesis waited for 10, leaving 10 images of a short route unpaired).
  int min_columns = 3;
  /// Until a place is confirmed, report the search's best candidate (from the first image on) as a guess:
  /// status searching, never steered by (thesis: nothing is reported while searching).
  bool report_guess = true;
  /// Slopes tried by the coarse line search (teach images per repeat image).
  std::vector<double> slopes = {0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0};
  /// Horizontal tolerance of the coarse descriptor match, in coarse cells (one cell = 8 J pixels).
  int coarse_shift = 2;
  /// Number of coarse candidates verified with the full similarity.
  int candidates = 6;
  /// Candidates closer than this many teach images are merged (non-maximum suppression).
  int candidate_separation = 10;
  /// Extra teach images searched on each side of a candidate line during verification.
  int margin = 6;
  /// Accept the search only when confidence >= this; otherwise report "searching" and retry next J.
  double min_confidence = 0.5;
  /// Records of at most this many teach images are searched exhaustively instead: the full S over the whole
  /// record x the recent repeat images, then the ordinary trend fit over it (confidence = its inlier column
  /// fraction). 0 = never [default].
  /// Cheap for short records (corridor: 110 images x 20 columns), and it does not depend on the coarse
  /// descriptor, which a J without a clear structure at 8x8 blocks does not support.
  int exhaustive_below = 0;
  /// Weight of the camera frames' appearance (DifferenceImage::appearance, a 16x12 thumbnail) beside the
  /// difference images in the search's line scores: each map is z-scored per repeat column and they are added,
  /// appearance times this weight. 0 = difference images alone (thesis).
  /// Why: difference images and appearance fail in different places (measured on the real corridor, kidnapped
  /// starts every 2nd image: the right place after 5 images for 53 % of the starts with difference images alone,
  /// 51 % with thumbnails alone, 92 % with both), so together they localize within a few images.
  double appearance_weight = 1.0;
  /// Horizontal tolerance of the appearance match, in thumbnail pixels (one = 1/16 of the image width).
  int appearance_shift = 1;
  /// Exhaustive search: a place is also confirmed when this many searches in a row found their best line at it
  /// (each one's newest position within the inlier distance of the one before, carried along its slope), the
  /// "confirmed on the following images" of an aliased route where few columns' own peaks lie on the true line.
  /// 0 = off. Measured on the real corridor (kidnapped starts every 3rd image, 20 images each): 3 confirms 77 %
  /// of the starts by the 6th image, 4 confirms 55 % (94 % by the 10th); the corridor pair per query 0.955 and
  /// 0.973 (the tracker that takes over lags where the guesses do not).
  int confirm_searches = 4;
  /// Start of route is an assumption, not a fact: on the first this many moving images the whole record is
  /// searched as well, with the assumed place as a candidate of its own. Where the start scores no better than
  /// the background while a place elsewhere scores above it, or the search confidently finds a place elsewhere,
  /// the global search's course takes over (guesses, then a confirmed place); a confirmed start ends the check.
  /// 0 = trust the start (thesis). Measured on derived repeats that start a third of the way along the route,
  /// with start_of_route: within +-5 frames 0.714 -> 1.000 (dashcam), 0.938 -> 1.000 (sim); docs/accuracy.md.
  /// 3 (= min_columns, when a search may first be confident) gives the same figures on the whole matrix as 5 at a
  /// quarter of the cost (offline repeat of a 1206-frame pair: +0.05 s CPU against +0.2 s for 5).
  int start_check = 3;

  void validate() const;
};

/// How the trend p(j) = m*j + b follows the immediate fits.
enum class TrendMode {
  /// Kalman filter over (position, rate) fed by each fit with its own covariance (from the fit's residuals and
  /// support); fits that disagree beyond the gate are rejected, and a run of mutually consistent rejected fits
  /// replaces the state (a real change of speed, or a wrong lock) [default].
  kalman,
  /// Eq. 3.12-3.13 as written: m and b blended with fixed weight lambda (thesis).
  lambda_blend,
};

struct PairingParams {
  /// Eq. 3.9 number of most recent repeat images in the similarity map (current one included).
  int w_r = 20;
  /// Eq. 3.10 number of teach images in the similarity map (window centred on the prediction).
  int w_t = 50;
  /// Eq. 3.12-3.13 trend update rate: m_j = lambda*m_{j-1} + (1-lambda)*m_fit (trend = lambda_blend only).
  double lambda = 0.98;
  /// How the trend follows the fits (kalman [default] or the thesis' lambda blend).
  TrendMode trend = TrendMode::kalman;
  /// Age weighting of the fit: a column k images old counts 0.5^(k / half life), so a change of speed wins the
  /// fit within a few images instead of after half the map. 0 = every column alike (thesis).
  double fit_half_life = 4.0;
  /// kalman: process noise per repeat image of the position (teach images) and of the rate (teach images per
  /// repeat image): how fast the robot's speed along the route may change between two difference images.
  /// The rate's noise is high on purpose: the filter measures positions only, and a robot accelerating from half
  /// to twice the teach speed in 20 difference images (3 s at 30 fps, tau 5) must be followed with little lag.
  /// 0.2 (was 0.15): the derived dashcam ramp (0.5x -> 2x over 55 frames) with start of route lagged 5.5 frames at
  /// the end of the acceleration, within +-5 frames 0.933 -> 1.000; the simulator's constant 0.5x pairing error
  /// 1.25 -> 1.28 frames, every other case of the matrix the same or better (the corridor keeps its 0.05).
  double position_noise = 0.3;
  double rate_noise = 0.2;
  /// kalman: relative standard deviation of the rate evidence from odometry (PairingTracker::observe_rate): wheel
  /// odometry is good to a few percent on a floor, less where wheels slip; 0.1 leaves the images the last word.
  double odometry_rate_sd = 0.1;
  /// kalman: a fit whose position lies further than sqrt(gate) standard deviations from the prediction is
  /// rejected (6.63 = chi-square with 1 degree of freedom at 99 %).
  double gate = 6.63;
  /// kalman: measure the position by the newest column's candidate on the fitted line (not the line's value).
  bool newest_position = true;
  /// kalman: after this many rejected fits in a row that agree with each other, the state is replaced by them.
  int switch_after = 3;
  /// A repeat J with less change (sum of J) than this fraction of the median of the recent ones is taken as the
  /// robot standing still: the pairing is held, the image is not evidence of motion. 0 = off (thesis).
  double standstill_fraction = 0.2;
  /// After this many images in a row without a supported trend (uncertain or lost), search the whole record
  /// again, in both start modes. 0 = never (thesis).
  int relocalize_after = 6;
  /// A repeat J that shows under this fraction of its paired teach J's changed pixels carries little of the evidence
  /// the pairing needs (a hazy or dim view the contrast match cannot restore, most of the view covered): its status
  /// is at best uncertain and its confidence is scaled by the fraction over this, so that a pairing made from next
  /// to nothing does not say "tracking". Reporting only: the estimate itself is made as before. Measured (derived
  /// repeats, the fraction's 10th-90th percentile): the teach's own view 0.85-1.17, half speed 0.56-0.64, occlusion
  /// 0.6 0.34-0.75, contrast 0.8 (matched) 0.87-1.67; occlusion 0.6 with contrast 0.8, which the pairing gets wrong
  /// 60-75 % of the time, 0.008-0.072. 0.15 lies between. 0 = off (thesis).
  double weak_evidence = 0.15;
  /// kalman, start of route: before min_columns, the newest column's strongest peak near the prediction (column
  /// z-score at least this) updates the position, so the rate is learnt from the first images. 0 = off.
  double warm_up_min_z = 1.5;
  /// Follow the heading: centre each repeat J's aROI neighbourhoods (Eq. 3.6 searches +-beta around the aROI's own
  /// column) on the repeat's recent horizontal shift against its paired teach images, once that shift leaves the
  /// inner half of the neighbourhood (|h| > beta / 2; within it the neighbourhood already holds the match with a
  /// margin, and Eq. 3.7 is computed as written). Why: a robot yawed by more than beta J pixels (12 of 256: 3 deg
  /// of a 60 deg camera) finds no aROI match at the right place, so the pairing fails exactly while the steering
  /// most needs it (measured on derived repeats shifted by 10 % of the width: within +-5 frames 0.41 dashcam,
  /// 0.65 simulator). The shift is measured like the dich.shift stage's (Eq. 3.15, heading_w_c), summed over the
  /// last heading_images pairs, and handed on with the pairing so that the stage need not compute it again.
  /// Off = the thesis.
  bool follow_heading = true;
  /// Eq. 3.15 column width of the heading measurement (J pixels); dich.shift reuses it when its w_c is the same.
  int heading_w_c = 16;
  /// Pair likelihoods summed for the heading (the newest pairs: a heading changes within a few images).
  int heading_images = 3;
  /// RANSAC hypotheses per fit (two points from different repeat columns each).
  int ransac_iterations = 200;
  /// A candidate point is an inlier when |i - (m*j + b)| <= this many teach images.
  double inlier_distance = 2.0;
  /// RANSAC random seed; each fit reseeds with (seed, repeat index), so results are reproducible.
  std::uint64_t seed = 0x5eed;
  /// Smallest accepted trend slope (teach images per repeat image). A moving robot makes progress along the
  /// route, and a standing one makes no difference images (standstill_fraction), so slopes near 0 are a
  /// look-alike, not a pose: 0.25 allows a repeat at a quarter of the teach speed. Thesis: 0.
  double slope_min = 0.25;
  /// Largest accepted trend slope.
  double slope_max = 3.0;
  /// Candidate points per repeat column: the strongest local maxima of its similarity column.
  int candidates_per_column = 3;
  /// Repeat images needed before the first fit (until then the initial trend is used). 3: a repeat at another
  /// speed than the teach is followed from the third image on (the 2016 code: 5).
  int min_columns = 3;
  /// A fit is a consensus when at least this fraction of columns has an inlier; otherwise "lost".
  double min_inlier_fraction = 0.5;
  /// Normalise every teach row of the similarity map before the fit: S(i, j) minus the mean of row i over the
  /// map's repeat columns, divided by its standard deviation. Off [default] = thesis. It removes horizontal
  /// stripes, i.e. teach images that score high against every repeat image (large changed areas, a lens ring),
  /// which otherwise win every column (corridor preset: on).
  bool normalise_rows = false;
  /// How the first trend is obtained.
  InitialMode initial = InitialMode::start_of_route;
  /// start_of_route: initial slope m_0.
  double initial_slope = 1.0;
  /// start_of_route: initial intercept b_0 (teach index paired with repeat index 0).
  double initial_intercept = 0.0;
  /// global_search settings.
  GlobalSearchParams global;

  void validate() const;
};

/// Where the first shift estimate's window is placed (Eq. 3.17 has no previous h for j = 0).
enum class ShiftStart {
  around_argmax,  ///< window of +-epsilon around the maximum of the summed likelihood [default].
  full_range,     ///< whole vector (thesis k_{0,0} = 0, k_{0,n} = n).
};

struct ShiftParams {
  /// Eq. 3.15 teach column width w_C in J pixels.
  int w_c = 16;
  /// Eq. 3.16 number of most recent pair likelihood vectors summed (current one included).
  int w_r = 20;
  /// Eq. 3.17 half width epsilon of the weighted-mean window around round(h_{j-1}), in J pixels.
  int epsilon = 24;
  /// Window of the very first estimate.
  ShiftStart start = ShiftStart::around_argmax;
  /// Heading tracking: the summed pair vectors are aligned along the line h - r*age that collects the most
  /// likelihood, for rates r up to this many J pixels per image (a drifting heading moves every older pair's
  /// peak; Eq. 3.16 is the case r = 0). Rates within a few percent of the best one's peak are blended with it
  /// (softmax), so that two nearly equal rates do not make the shift jump. 0 = Eq. 3.16 as written (thesis).
  double rate_max = 3.0;
  /// Age weighting of the sum: a pair vector k images old counts 0.5^(k / half life). 0 = equal (thesis).
  double half_life = 6.0;
  /// Eq. 3.17 weights are the likelihood minus this fraction of the window's peak (clipped at 0), so the mean
  /// is taken over the peak, not over its broad base (or a side lobe inside the window). 0 = max(s, 0) as written
  /// (thesis). Measured on derived dashcam and simulated repeats (shift MAE, camera px, 0 / 0.5 / 0.7 / 0.85):
  /// constant shift 2.35 / 0.33 / 0.02 / 0.04, weaving 2.40 / 0.67 / 0.89 / 1.06, simulated shift 0.17 / 1.46 /
  /// 0.03 / 0.03 — 0.7 is the best overall.
  double peak_floor = 0.7;

  void validate() const;
};

/// Everything the repeat-side localizer needs (difference parameters belong to the teach memory).
struct LocalizerParams {
  AroiParams aroi;
  SimilarityParams similarity;
  PairingParams pairing;
  ShiftParams shift;

  void validate() const;
};

}  // namespace dich
