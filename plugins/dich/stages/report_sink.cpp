// dich.report: the offline outputs of a repeat run — estimates CSV (written as it goes), similarity and shift
// maps in the thesis layout, and, with ground truth, the pairing and shift errors.
#include "report_sink.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include <dichflow/csv.hpp>
#include <dichflow/log.hpp>
#include <dichflow/plot/plot.hpp>

#include "dich/messages.hpp"
#include "teach_memory_resource.hpp"

namespace fs = std::filesystem;

namespace dich::stages {

namespace {

// A finite number (NaN and inf are refused: a NaN frame or shift would silently drop out of every comparison).
double to_number(const std::string& s, const std::string& file, int line, const std::string& column) {
  try {
    std::size_t used = 0;
    double v = std::stod(s, &used);
    if (used == s.size() && std::isfinite(v)) return v;
    if (used == s.size())
      throw std::runtime_error(file + ":" + std::to_string(line) + ": " + column + " is '" + s + "', not a finite number");
  } catch (const std::invalid_argument&) {
  } catch (const std::out_of_range&) {
  }
  throw std::runtime_error(file + ":" + std::to_string(line) + ": " + column + " '" + s + "' is not a number");
}

}  // namespace

std::vector<GroundTruthRow> load_route_ground_truth(const std::string& file, int j_width, std::string* shift_truth) {
  // Only a regular file of sane size: a FIFO would block the run, a device never ends (a truth file has one
  // short line per repeat frame: 256 MB is millions of them).
  std::error_code ec;
  const auto st = fs::status(file, ec);
  if (fs::exists(st) && !fs::is_regular_file(st))
    throw std::runtime_error("ground truth " + file + " is not a regular file (" +
                             (fs::is_directory(st) ? "a directory" : fs::is_fifo(st) ? "a FIFO" : "a device or socket") +
                             "): give the CSV file written by graphs/ground_truth.yaml, a ranges file or the simulator's truth");
  if (fs::exists(st) && fs::file_size(file, ec) > (256u << 20))
    throw std::runtime_error("ground truth " + file + " has " + std::to_string(fs::file_size(file, ec)) +
                             " bytes, more than any ground-truth CSV (256 MB): is it the right file?");
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open ground truth " + file + (fs::exists(file) ? " (permissions?)" : ": no such file"));
  dichflow::csv::Reader csv(in, file, {.comments = true, .trim = true});
  std::vector<std::string> cols, f;
  csv.next(cols);
  const std::string header = dichflow::csv::join(cols);
  auto col = [&](const std::string& name) -> int {
    auto it = std::find(cols.begin(), cols.end(), name);
    return it == cols.end() ? -1 : static_cast<int>(it - cols.begin());
  };
  enum { Tool, Ranges, Sim } kind;
  int c_repeat, c_teach_lo, c_teach_hi, c_shift = -1, c_width = -1;
  if (col("teach_frame") >= 0 && col("repeat_frame") >= 0) {
    kind = Tool;
    c_repeat = col("repeat_frame");
    c_teach_lo = c_teach_hi = col("teach_frame");
    c_shift = col("shift_px");
    c_width = col("image_width");
    // shift_px is in pixels of an image image_width wide; without the width it cannot be brought to J pixels,
    // and taking it as J pixels would be wrong by the ratio of the two widths.
    if (c_shift >= 0 && c_width < 0)
      throw std::runtime_error("ground truth " + file + ": a shift_px column without image_width: the shifts cannot be scaled to the " +
                               std::to_string(j_width) + "-pixel difference images (add the image_width of the images the shifts "
                               "were measured on, as the ground-truth tool writes it, or drop the shift_px column)");
  } else if (col("query_index") >= 0 && col("first_ref_index") >= 0 && col("last_ref_index") >= 0) {
    kind = Ranges;
    c_repeat = col("query_index");
    c_teach_lo = col("first_ref_index");
    c_teach_hi = col("last_ref_index");
  } else if (col("teach_frame") >= 0 && col("frame") >= 0) {
    kind = Sim;
    c_repeat = col("frame");
    c_teach_lo = c_teach_hi = col("teach_frame");
    c_shift = col("expected_shift_px");
  } else {
    throw std::runtime_error("ground truth " + file + ": unknown columns '" + header +
                             "'; expected teach_frame,repeat_frame,shift_px,image_width (ground-truth tool), "
                             "query_index,first_ref_index,last_ref_index (ranges), or frame,...,teach_frame,...,expected_shift_px (simulator)");
  }
  if (shift_truth) *shift_truth = c_shift < 0 ? "" : kind == Tool ? "given" : "heading only";
  std::vector<GroundTruthRow> rows;
  while (csv.next(f)) {
    const int n = static_cast<int>(csv.line());
    const int need = std::max({c_repeat, c_teach_lo, c_teach_hi, c_shift, c_width});
    if (static_cast<int>(f.size()) <= need) throw std::runtime_error(file + ":" + std::to_string(n) + ": expected " + std::to_string(need + 1) + " columns");
    GroundTruthRow r;
    r.repeat_frame = to_number(f[c_repeat], file, n, cols[c_repeat]);
    r.teach_first = to_number(f[c_teach_lo], file, n, cols[c_teach_lo]);
    r.teach_last = to_number(f[c_teach_hi], file, n, cols[c_teach_hi]);
    r.range = kind == Ranges;
    if (r.repeat_frame < 0 || r.teach_first < 0)
      throw std::runtime_error(file + ":" + std::to_string(n) + ": frame numbers are never negative");
    if (r.teach_last < r.teach_first)
      throw std::runtime_error(file + ":" + std::to_string(n) + ": reversed range: " + cols[c_teach_lo] + " " + f[c_teach_lo] + " > " +
                               cols[c_teach_hi] + " " + f[c_teach_hi] + " (the first frame of a range comes first)");
    if (c_shift >= 0 && !f[c_shift].empty()) {
      double s = to_number(f[c_shift], file, n, "shift_px");
      if (kind == Tool) {
        const double w = to_number(f[c_width], file, n, "image_width");
        if (!(w >= 1)) throw std::runtime_error(file + ":" + std::to_string(n) + ": image_width is " + f[c_width] + "; it must be a width in pixels (>= 1)");
        r.camera_width = w;
        s *= static_cast<double>(j_width) / w;  // camera px -> J px
      }
      r.shift = s;
    }
    rows.push_back(r);
  }
  std::sort(rows.begin(), rows.end(), [](auto& a, auto& b) { return a.repeat_frame < b.repeat_frame; });
  if (rows.empty()) throw std::runtime_error("ground truth " + file + " has no rows");
  return rows;
}

dichflow::StageSpec ReportSink::spec() {
  dichflow::StageSpec s("dich.report",
                        "Offline repeat outputs: estimates CSV, similarity and shift maps (thesis Figs 5.3/5.4), and errors against ground truth");
  s.sink()
      .input<dich::msg::Pairing>("pairing", "from dich.pairing")
      .optional_input<dich::msg::Shift>("shift", "from dich.shift (absent while not localized)");
  s.resource("memory", "dich.teach_memory", "the teach memory (for teach camera frames)");
  s.required<std::string>("output", "output directory (created): estimates.csv, similarity_map.png, shift_map.png, summary.yaml").path();
  s.param<std::string>("ground_truth", "",
                       "optional CSV: ground-truth tool (teach_frame,repeat_frame,shift_px,image_width), ranges "
                       "(query_index,first_ref_index,last_ref_index) or simulator (frame,...,teach_frame,...,expected_shift_px); camera frames")
      .path();
  s.param<bool>("ground_truth_from_run", false,
                "the ground truth is written by another stage of this graph (the simulator's) and read at the end; "
                "false: the file must exist when the graph starts");
  s.param<double>("pairing_tolerance", 2.0, "a pairing within this many teach images of the truth counts as correct").min(0).unit("teach images");
  s.param<double>("shift_tolerance", 4.0, "a shift within this many pixels of the truth counts as correct").min(0).unit("J px");
  s.param<double>("frame_tolerance", 5.0,
                  "camera-unit metrics (docs/accuracy.md): a pairing within this many teach camera frames of the truth is right")
      .min(0)
      .unit("camera frames");
  s.param<std::string>("title", "", "figure title (default: the output directory's name)");
  s.param<bool>("plots", true, "write the map PNGs at the end");
  s.param<bool>("svg", false, "also write the maps as SVG beside the PNGs (similarity_map.svg, shift_map.svg: vector, for papers)");
  s.param<std::int64_t>("max_map_columns", 2048,
                        "map columns kept for the figures (~2.4 KB each); past it neighbours are merged pairwise, so a long online "
                        "run's report stays under ~5 MB instead of growing ~50 MB an hour; 0 = one column per repeat image")
      .min(0);
  return s;
}

void ReportSink::configure(const dichflow::Config& c) {
  memory_ = c.resource<TeachMemoryResource>("memory");
  out_dir_ = c.get<std::string>("output");
  gt_file_ = c.get<std::string>("ground_truth");
  pair_tol_ = c.get<double>("pairing_tolerance");
  shift_tol_ = c.get<double>("shift_tolerance");
  frame_tol_ = c.get<double>("frame_tolerance");
  title_ = c.get<std::string>("title");
  plots_ = c.get<bool>("plots");
  svg_ = c.get<bool>("svg");
  sim_columns_ = MapColumns(static_cast<std::size_t>(c.get<std::int64_t>("max_map_columns")));
  shift_columns_ = MapColumns(static_cast<std::size_t>(c.get<std::int64_t>("max_map_columns")));
  if (title_.empty()) title_ = fs::path(out_dir_).filename().string();
  // Ground truth written by another stage of the same run (the simulator's) exists only at the end: check
  // now what can be checked, load it in stop(). A file given by the user must be there now, not after the run.
  if (!gt_file_.empty() && !fs::exists(gt_file_) && !c.get<bool>("ground_truth_from_run"))
    throw std::runtime_error("ground truth " + gt_file_ + ": no such file (a CSV from graphs/ground_truth.yaml, ranges or the "
                             "simulator's truth; set ground_truth_from_run: true if a stage of this graph writes it)");
  if (!gt_file_.empty() && fs::exists(gt_file_)) (void)load_route_ground_truth(gt_file_, memory_->params().width);
}

void ReportSink::start() {
  fs::create_directories(out_dir_);
  csv_.open(fs::path(out_dir_) / "estimates.csv");
  if (!csv_) throw std::runtime_error("cannot write " + (fs::path(out_dir_) / "estimates.csv").string());
  csv_ << "repeat_index,repeat_first_frame,repeat_last_frame,repeat_stamp,status,localized,lost,teach_index,teach_first_frame,teach_last_frame,"
          "m,b,confidence,shift_px,shift_valid\n";
}

// Fractional teach J index of a teach camera frame: J k is placed at the middle of its frame range.
double ReportSink::teach_index_of_frame(double frame) const {
  const auto& mem = *memory_->memory();
  const std::size_t n = mem.size();
  auto centre = [&](std::size_t k) {
    auto i = mem.info(k);
    return 0.5 * (static_cast<double>(i.first_frame) + static_cast<double>(i.last_frame));
  };
  // Outside the record, extend linearly with the spacing of the first / last two images (at least one frame).
  if (frame <= centre(0)) return (frame - centre(0)) / std::max(1.0, centre(std::min<std::size_t>(1, n - 1)) - centre(0));
  std::size_t lo = 0, hi = n - 1;
  if (frame >= centre(hi)) return static_cast<double>(hi) + (frame - centre(hi)) / std::max(1.0, centre(hi) - centre(hi > 0 ? hi - 1 : 0));
  while (hi - lo > 1) {
    std::size_t mid = (lo + hi) / 2;
    (centre(mid) <= frame ? lo : hi) = mid;
  }
  return static_cast<double>(lo) + (frame - centre(lo)) / (centre(hi) - centre(lo));
}

// Ground truth at a repeat camera frame: interpolated between rows, never extrapolated.
std::optional<GroundTruthRow> ReportSink::truth_at(double repeat_frame) const {
  if (gt_.empty() || repeat_frame < gt_.front().repeat_frame || repeat_frame > gt_.back().repeat_frame) return std::nullopt;
  auto it = std::lower_bound(gt_.begin(), gt_.end(), repeat_frame, [](auto& r, double f) { return r.repeat_frame < f; });
  if (it->repeat_frame == repeat_frame || it == gt_.begin()) return *it;
  const auto& a = *(it - 1);
  const auto& b = *it;
  if (a.range) return std::abs(repeat_frame - a.repeat_frame) <= std::abs(b.repeat_frame - repeat_frame) ? a : b;
  const double t = (repeat_frame - a.repeat_frame) / (b.repeat_frame - a.repeat_frame);
  GroundTruthRow r = a;
  r.repeat_frame = repeat_frame;
  r.teach_first = a.teach_first + t * (b.teach_first - a.teach_first);
  r.teach_last = a.teach_last + t * (b.teach_last - a.teach_last);
  if (a.shift && b.shift) r.shift = *a.shift + t * (*b.shift - *a.shift);
  return r;
}

void ReportSink::process(dichflow::ProcessContext& ctx) {
  const auto& p = ctx.in<dich::msg::Pairing>("pairing");
  const dich::msg::Shift* s = ctx.maybe<dich::msg::Shift>("shift");
  const auto& r = p.result;
  Row row;
  row.j = static_cast<double>(r.repeat_index);
  row.localized = r.localized;
  row.guess = r.guess;
  row.lost = r.lost;
  row.teach_index = static_cast<double>(r.teach_index);
  row.teach_first = static_cast<double>(r.teach.first_frame);
  row.teach_last = static_cast<double>(r.teach.last_frame);
  row.repeat_first = static_cast<double>(p.repeat->j.first_frame);
  row.repeat_last = static_cast<double>(p.repeat->j.last_frame);
  row.repeat_mid = 0.5 * (row.repeat_first + row.repeat_last);
  if (s) {
    row.has_shift = true;
    row.shift = s->result.h;
    shift_columns_.add(row.j, -s->result.max_shift, s->result.likelihood.data(), s->result.likelihood.size());
  }
  sim_columns_.add(row.j, static_cast<double>(r.window_first), r.similarity.data(), r.similarity.size());
  rows_.push_back(row);

  auto num = [](double v) {
    std::ostringstream o;
    o << std::setprecision(8) << v;
    return o.str();
  };
  csv_ << r.repeat_index << ',' << p.repeat->j.first_frame << ',' << p.repeat->j.last_frame << ',' << num(p.repeat->j.last_stamp) << ','
       << dich::to_string(r.status) << ',' << r.localized << ',' << r.lost << ',' << r.teach_index << ','
       << (r.localized ? std::to_string(r.teach.first_frame) : "") << ',' << (r.localized ? std::to_string(r.teach.last_frame) : "") << ','
       << num(r.m) << ',' << num(r.b) << ',' << num(r.confidence) << ',' << (s ? num(s->result.h) : "") << ',' << (s ? s->result.valid : 0) << '\n';
  csv_.flush();
}

ReportSummary ReportSink::summarize() const {
  ReportSummary m;
  m.repeat_images = rows_.size();
  double pair_abs = 0, shift_abs = 0;
  for (auto& r : rows_) {
    if (r.localized) ++m.localized;
    if (r.lost) ++m.lost;
    if (!r.has_gt) continue;
    ++m.with_truth;
    if (!r.localized) continue;  // counted as wrong: no pairing
    pair_abs += std::abs(r.pairing_error);
    ++m.pairing_evaluated;
    // A range is the set of right answers: correct when the paired J's frames overlap it (no tolerance).
    if (r.gt_range ? r.pairing_error == 0.0 : std::abs(r.pairing_error) <= pair_tol_) ++m.pairing_correct;
    if (r.has_shift && !std::isnan(r.gt_shift)) {
      const double e = r.shift - r.gt_shift;
      shift_abs += std::abs(e);
      ++m.shift_evaluated;
      if (std::abs(e) <= shift_tol_) ++m.shift_correct;
    }
  }
  m.pairing_mae = m.pairing_evaluated ? pair_abs / m.pairing_evaluated : NAN;
  m.shift_mae = m.shift_evaluated ? shift_abs / m.shift_evaluated : NAN;
  m.pairing_fraction = m.with_truth ? static_cast<double>(m.pairing_correct) / m.with_truth : NAN;
  m.shift_fraction = m.shift_evaluated ? static_cast<double>(m.shift_correct) / m.shift_evaluated : NAN;

  // Camera units (docs/accuracy.md). A range is the set of right answers already: no tolerance around it.
  m.frame_tolerance = truth_is_ranges() ? 0.0 : frame_tol_;
  std::vector<dich::ImageOutcome> outcomes;
  outcomes.reserve(rows_.size());
  double px_abs = 0;
  for (auto& r : rows_) {
    outcomes.push_back({r.has_gt, r.localized, r.pairing_error_frames, r.guess});
    if (r.has_gt && r.localized && !std::isnan(r.shift_error_px)) {
      px_abs += std::abs(r.shift_error_px);
      m.shift_px_max = m.shift_px_evaluated ? std::max(m.shift_px_max, std::abs(r.shift_error_px)) : std::abs(r.shift_error_px);
      ++m.shift_px_evaluated;
    }
  }
  m.tracking = dich::tracking_metrics(outcomes, m.frame_tolerance);
  m.shift_px_mae = m.shift_px_evaluated ? px_abs / m.shift_px_evaluated : NAN;
  // Per ground-truth row: rows_ are in repeat order with increasing frames, so a binary search finds the image.
  for (const auto& g : gt_) {
    ++m.query_rows;
    auto it = std::lower_bound(rows_.begin(), rows_.end(), g.repeat_frame, [](const Row& r, double q) { return r.repeat_last < q; });
    if (it == rows_.end() || !(g.repeat_frame > it->repeat_first) || !it->localized) continue;
    const bool right = g.range ? it->teach_last >= g.teach_first && it->teach_first <= g.teach_last
                               : it->has_gt && std::abs(it->pairing_error_frames) <= frame_tol_;
    m.query_right += right;
  }
  m.query_fraction = m.query_rows ? static_cast<double>(m.query_right) / m.query_rows : NAN;
  return m;
}

void ReportSink::attach_truth() {
  gt_ = load_route_ground_truth(gt_file_, memory_->params().width, &shift_truth_);
  std::ofstream ev(fs::path(out_dir_) / "evaluation.csv");
  // Columns are only ever appended (readers index them): the camera-unit errors come last.
  ev << "repeat_index,teach_index,gt_teach_index,pairing_error,shift_px,gt_shift_px,shift_error,gt_teach_frame,pairing_error_frames,"
        "shift_error_camera_px\n"
     << std::setprecision(6);
  for (auto& row : rows_) {
    auto gt = truth_at(row.repeat_mid);
    if (!gt) continue;
    row.has_gt = true;
    row.gt_range = gt->range;
    row.gt_first = gt->teach_first;
    row.gt_last = gt->teach_last;
    row.gt_index = teach_index_of_frame(0.5 * (gt->teach_first + gt->teach_last));
    if (gt->shift) row.gt_shift = *gt->shift;
    if (row.localized) {
      if (!row.gt_range) {
        row.pairing_error = row.teach_index - row.gt_index;
        // The paired J stands for its middle frame, as the repeat J for its own (where the truth was taken).
        row.pairing_error_frames = 0.5 * (row.teach_first + row.teach_last) - gt->teach_first;
      } else if (row.teach_last >= row.gt_first && row.teach_first <= row.gt_last) {
        row.pairing_error = 0.0;  // the paired J's frames overlap the range
        row.pairing_error_frames = 0.0;
      } else {
        const double lo = teach_index_of_frame(row.gt_first), hi = teach_index_of_frame(row.gt_last);
        row.pairing_error = row.teach_index < lo ? row.teach_index - lo : row.teach_index - hi;
        row.pairing_error_frames = row.teach_last < row.gt_first ? row.teach_last - row.gt_first : row.teach_first - row.gt_last;
      }
      if (row.has_shift && gt->shift && gt->camera_width)
        row.shift_error_px = (row.shift - row.gt_shift) * *gt->camera_width / memory_->params().width;
    }
    ev << row.j << ',' << (row.localized ? row.teach_index : NAN) << ',' << row.gt_index << ',' << row.pairing_error << ','
       << row.shift << ',' << row.gt_shift << ',' << row.shift - row.gt_shift << ',' << 0.5 * (gt->teach_first + gt->teach_last) << ','
       << row.pairing_error_frames << ',' << row.shift_error_px << '\n';
  }
}

void ReportSink::stop() {
  if (!csv_.is_open()) return;
  csv_.close();
  if (!gt_file_.empty()) attach_truth();
  const ReportSummary m = summarize();
  // Keys and values as scripts/accuracy.sh and the tests read them ("key: value" lines; flags as 0/1).
  YAML::Emitter y;
  y.SetDoublePrecision(6);
  auto put = [&y](const char* key, const auto& value) { y << YAML::Key << key << YAML::Value << value; };
  y << YAML::Comment("dich.report summary: indices count difference images (J); shift in J pixels (+ = repeat content to the right)")
    << YAML::BeginMap;
  put("repeat_images", m.repeat_images);
  put("localized", m.localized);
  put("lost", m.lost);
  put("teach_images", memory_->memory()->size());
  if (!gt_file_.empty()) {
    y << YAML::Key << "ground_truth" << YAML::Value << YAML::DoubleQuoted << gt_file_;
    put("with_truth", m.with_truth);
    // Ranges are sets of right answers (no tolerance); single frames count within pairing_tolerance.
    if (truth_is_ranges()) {
      put("pairing_truth", "ranges");
    } else {
      put("pairing_truth", "frames");
      put("pairing_tolerance", pair_tol_);
    }
    put("pairing_correct", m.pairing_correct);
    put("pairing_fraction", m.pairing_fraction);
    if (m.pairing_evaluated) put("pairing_mae", m.pairing_mae);
    if (m.shift_evaluated) {
      put("shift_truth", shift_truth_);
      if (shift_truth_ == "heading only") y << YAML::Comment("leaves out the parallax of a lateral offset");
      put("shift_tolerance", shift_tol_);
      put("shift_mae", m.shift_mae);
      put("shift_fraction", m.shift_fraction);
    }
    // Camera units (docs/accuracy.md "Metrics"): teach camera frames and camera pixels; positions count
    // difference images from 1; a key is left out when there is nothing to measure (e.g. never localized).
    const auto& t = m.tracking;
    y << YAML::Newline
      << YAML::Comment("camera units: pairing error in teach camera frames, shift error in camera px; positions count difference images from 1");
    put("frame_tolerance", m.frame_tolerance);
    put("within_frames", t.right);
    put("within_frames_fraction", t.fraction);
    if (!std::isnan(t.error_mae)) {
      put("pairing_error_frames_mae", t.error_mae);
      put("pairing_error_frames_max", t.error_max);
    }
    if (t.first_localized) put("first_localized", t.first_localized);
    if (t.guesses) {
      put("guesses", t.guesses);
      y << YAML::Comment("localized images that were the global search's unconfirmed best candidate");
    }
    if (t.first_right) put("first_within", t.first_right);
    put("recover_episodes", t.episodes);
    if (t.episodes) {
      put("recover_max", t.recover_max);
      put("recover_mean", t.recover_mean);
      put("unrecovered", static_cast<int>(t.unrecovered));
    }
    if (m.shift_px_evaluated) {
      put("shift_error_px_mae", m.shift_px_mae);
      put("shift_error_px_max", m.shift_px_max);
    }
    put("query_rows", m.query_rows);
    put("query_right", m.query_right);
    put("query_fraction", m.query_fraction);
  }
  y << YAML::EndMap;
  std::ofstream(fs::path(out_dir_) / "summary.yaml") << y.c_str() << '\n';
  std::string one_line = "dich.report: " + std::to_string(m.repeat_images) + " repeat images, " + std::to_string(m.localized) + " localized";
  if (!gt_file_.empty()) {
    std::ostringstream o;
    o << std::setprecision(3) << "; pairing ";
    if (truth_is_ranges())
      o << "inside the truth ranges: " << m.pairing_fraction;
    else
      o << "within " << pair_tol_ << ": " << m.pairing_fraction;
    if (m.pairing_evaluated) o << " (MAE " << m.pairing_mae << " images)";
    if (m.shift_evaluated) o << "; shift MAE " << m.shift_mae << " J px" << (shift_truth_ == "heading only" ? " (against a heading-only truth)" : "");
    if (!truth_is_ranges()) o << "; within " << m.frame_tolerance << " camera frames: " << m.tracking.fraction;
    if (m.shift_px_evaluated) o << ", shift MAE " << m.shift_px_mae << " camera px";
    one_line += o.str();
  }
  dichflow::log_info(one_line + " -> " + out_dir_);
  // Truth that matches no repeat image of this run evaluates nothing: a "pairing within 2: nan" and exit 0 would
  // pass for a result. (The outputs above are written, for a look at what ran.)
  std::string no_truth;
  if (!gt_file_.empty() && m.with_truth == 0 && m.repeat_images > 0) {
    std::ostringstream o;
    o << "ground truth " << gt_file_ << " covers repeat frames " << (gt_.empty() ? 0.0 : gt_.front().repeat_frame) << " to "
      << (gt_.empty() ? 0.0 : gt_.back().repeat_frame) << ", but none of this run's " << m.repeat_images << " repeat images (frames "
      << (rows_.empty() ? 0.0 : rows_.front().repeat_mid) << " to " << (rows_.empty() ? 0.0 : rows_.back().repeat_mid)
      << ") falls in that span: nothing was evaluated (is it the truth of another repeat record?)";
    no_truth = o.str();
  }
  if (plots_) save_plots();
  if (!no_truth.empty()) throw std::runtime_error(no_truth);
}

void ReportSink::save_plots() {

  namespace plot = dichflow::plot;
  plot::MapPlot sim = plot::similarity_map_defaults();
  sim.title = title_ + ": similarity map";
  for (auto& c : sim_columns_.columns())
    sim.columns.push_back({sim_columns_.centre(c), c.first_y, 1.0, std::vector<double>(c.values.begin(), c.values.end())});
  plot::MapPlot sh = plot::shift_map_defaults();
  sh.title = title_ + ": shift map";
  for (auto& c : shift_columns_.columns())
    sh.columns.push_back({shift_columns_.centre(c), c.first_y, 1.0, std::vector<double>(c.values.begin(), c.values.end())});
  double gt_shift_span = 0;
  for (auto& r : rows_) {
    sim.estimate.push_back({r.j, r.localized ? r.teach_index : NAN});
    sim.ground_truth.push_back({r.j, r.has_gt ? r.gt_index : NAN});
    sh.estimate.push_back({r.j, r.has_shift ? r.shift : NAN});
    sh.ground_truth.push_back({r.j, r.has_gt && !std::isnan(r.gt_shift) ? r.gt_shift : NAN});
    if (r.has_shift) gt_shift_span = std::max(gt_shift_span, std::abs(r.shift));
    if (r.has_gt && !std::isnan(r.gt_shift)) gt_shift_span = std::max(gt_shift_span, std::abs(r.gt_shift));
  }
  // Show the shifts that matter, not the whole +-(width - w_c) likelihood range.
  const double span = std::max(16.0, std::ceil(gt_shift_span * 1.5 / 8) * 8);
  sh.y_min = -span;
  sh.y_max = span;
  plot::save((fs::path(out_dir_) / "similarity_map.png").string(), sim, svg_);
  if (!sh.columns.empty()) plot::save((fs::path(out_dir_) / "shift_map.png").string(), sh, svg_);
}

}  // namespace dich::stages
