// groundtruth.tool: the thesis' ground-truth tool (4.2.3) as a source stage driving an OpenCV window over two
// teach records; the logic is groundtruth_core's Session. All HighGUI calls run on one thread owned by the
// stage (the Qt back end needs one GUI thread that also pumps events), and keys can be scripted from a file
// so that the tool runs without a person (tests) or without a display (window: off).
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <dichflow/log.hpp>
#include <dichflow/plugin.hpp>

#include "dichflow/groundtruth/groundtruth.hpp"
#include "dichflow/record/record.hpp"
#include "groundtruth/messages.hpp"

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
namespace gt = dichflow::groundtruth;
namespace rec = dichflow::record;

// Whether an X display can be reached, judged without connecting: Qt aborts the process when it cannot.
bool display_reachable(std::string* why) {
  const char* d = std::getenv("DISPLAY");
  if (!d || !*d) {
    *why = "$DISPLAY is not set";
    return false;
  }
  const std::string s(d);
  const auto colon = s.rfind(':');
  if (colon != std::string::npos) {
    const std::string host = s.substr(0, colon);
    std::string num = s.substr(colon + 1);
    num = num.substr(0, num.find('.'));
    struct stat st {};
    if ((host.empty() || host == "unix") && ::stat(("/tmp/.X11-unix/X" + num).c_str(), &st) != 0) {
      *why = "DISPLAY=" + s + " but no X server listens there (/tmp/.X11-unix/X" + num + " is missing)";
      return false;
    }
  }
  return true;
}

// Scripted keys: whitespace-separated tokens, '#' to end of line is a comment, TOKEN*N repeats.
// Tokens: up down left right pgup pgdn fast_left fast_right enter skip space quit esc (any case), a decimal
// integer (a raw cv::waitKeyEx code, e.g. 65362), or one character (its ASCII code: a d w s A D n q ...).
std::vector<int> read_keys(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("keys: cannot read " + file);
  std::vector<int> codes;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    std::istringstream ts(line);
    std::string tok;
    while (ts >> tok) {
      int repeat = 1;
      if (auto star = tok.rfind('*'); star != std::string::npos && star > 0 && star + 1 < tok.size()) {
        try {
          repeat = std::stoi(tok.substr(star + 1));
        } catch (...) {
          throw std::runtime_error(file + ":" + std::to_string(lineno) + ": bad repeat count in '" + tok + "'");
        }
        tok.resize(star);
      }
      std::string low = tok;
      for (auto& ch : low) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      int code = -1;
      static const std::pair<const char*, int> names[] = {
          {"up", 65362},       {"down", 65364},       {"left", 65361},   {"right", 65363},  {"pgup", 65365}, {"pageup", 65365},
          {"pgdn", 65366},     {"pagedown", 65366},   {"fast_left", 'A'}, {"fast_right", 'D'}, {"enter", 13}, {"return", 13},
          {"skip", 'n'},       {"space", ' '},        {"quit", 'q'},     {"esc", 27},       {"escape", 27}};
      if (tok.size() == 1) code = static_cast<unsigned char>(tok[0]);
      for (auto& [n, c] : names)
        if (low == n) code = c;
      if (code < 0 && std::all_of(tok.begin(), tok.end(), [](unsigned char ch) { return std::isdigit(ch); })) code = std::stoi(tok);
      if (code < 0 || (tok.size() > 1 && gt::normalise_key(code) == gt::Key::None))
        throw std::runtime_error(file + ":" + std::to_string(lineno) + ": unknown key '" + tok +
                                 "' (use up down left right pgup pgdn fast_left fast_right enter skip quit esc, a character, or a raw key code)");
      for (int k = 0; k < repeat; ++k) codes.push_back(code);
    }
  }
  return codes;
}

gt::FrameSource frames_of(const std::shared_ptr<rec::Reader>& r, double zoom) {
  auto number = [r](std::size_t i) { return static_cast<std::int64_t>(r->row(i).frame_number); };
  if (zoom == 1.0) return {r->size(), [r](std::size_t i) { return r->frame(i); }, number};
  return {r->size(),
          [r, zoom](std::size_t i) {
            cv::Mat z;
            cv::resize(r->frame(i), z, cv::Size(), zoom, zoom, zoom > 1 ? cv::INTER_LINEAR : cv::INTER_AREA);
            return z;
          },
          number};
}

class Tool : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("groundtruth.tool",
                "The ground-truth tool (thesis 4.2.3): shows every tau-th teach frame with the chosen repeat frame slid over it at 50 %; "
                "UP/DOWN pick the repeat frame, LEFT/RIGHT slide it, ENTER records the match (console + file), N skips, Q/ESC quits "
                "(the graph then stops). Keys are listed in the window");
    s.source().output<dichflow::msgs::GroundTruthMatch>("match", "each match as it is recorded (also written to `output`)");
    s.required<std::string>("teach", "teach record directory").path();
    s.required<std::string>("repeat", "repeat record directory").path();
    s.required<std::string>("output", "ground-truth CSV (teach_frame,repeat_frame,shift_px,image_width); appended to when it exists").path();
    s.param<std::int64_t>("tau", 5, "show every tau-th anchor frame").min(1);
    s.param<std::int64_t>("step", 1, "LEFT/RIGHT slide step (A/D: 10 steps)").min(1).unit("px");
    s.param<std::string>("anchor", "teach", "which record is stepped through by tau (the other is searched with UP/DOWN)").choices({"teach", "repeat"});
    s.param<std::int64_t>("first_anchor", 0, "start at this anchor index (resume a session)").min(0);
    s.param<std::int64_t>("first_other", 0, "initial candidate index in the other record").min(0);
    s.param<std::string>("keys", "", "file of scripted keys (tests, demos): tokens up down left right pgup pgdn enter skip quit esc, chars, "
                                     "raw codes, TOKEN*N; when they run out the tool quits").path();
    s.param<std::int64_t>("key_delay", 0, "pause before each scripted key while a window is shown").min(0).unit("ms");
    s.param<std::string>("window", "auto", "auto: a window when a display is reachable, else headless if keys are scripted; on: a window "
                                           "(fails without a display); off: headless (needs keys)").choices({"auto", "on", "off"});
    s.param<std::string>("snapshot", "", "save the last composed view (overlay + key legend) as an image file at the end").path();
    s.param<bool>("console", true, "print each match to standard output");
    s.param<double>("zoom", 1.0, "magnify frames for viewing (small cameras); slide steps are then zoomed px, and recorded shifts are "
                                 "converted back to camera px (rounded)").range(0.25, 8);
    return s;
  }
  void configure(const Config& c) override {
    teach_ = c.get<std::string>("teach");
    repeat_ = c.get<std::string>("repeat");
    output_ = c.get<std::string>("output");
    opts_.tau = static_cast<std::size_t>(c.get<std::int64_t>("tau"));
    opts_.shift_step_px = static_cast<int>(c.get<std::int64_t>("step"));
    opts_.anchor_is_teach = c.get<std::string>("anchor") == "teach";
    opts_.first_anchor = static_cast<std::size_t>(c.get<std::int64_t>("first_anchor"));
    opts_.first_other = static_cast<std::size_t>(c.get<std::int64_t>("first_other"));
    keys_file_ = c.get<std::string>("keys");
    key_delay_ms_ = static_cast<int>(c.get<std::int64_t>("key_delay"));
    window_mode_ = c.get<std::string>("window");
    snapshot_ = c.get<std::string>("snapshot");
    console_ = c.get<bool>("console");
    if (!keys_file_.empty()) {
      keys_ = read_keys(keys_file_);
      scripted_ = true;
    }
    name_ = c.name();
    zoom_ = c.get<double>("zoom");
  }
  void start() override {
    std::string why;
    const bool reachable = display_reachable(&why);
    if (window_mode_ == "off") {
      show_ = false;
      if (!scripted_) throw std::runtime_error("window: off needs scripted keys (the `keys` parameter): nobody could drive the tool");
    } else if (window_mode_ == "on" || !scripted_) {
      if (!reachable)
        throw std::runtime_error("groundtruth.tool cannot open a window: " + why +
                                 ". Run it where a display is available (set DISPLAY), or in a virtual X server: Xvfb :99 & DISPLAY=:99 dichflow run ...");
      show_ = true;
    } else {
      show_ = reachable;  // auto with scripted keys: headless when there is no display
    }
    teach_reader_ = std::make_shared<rec::Reader>(rec::Reader::open(teach_));
    repeat_reader_ = std::make_shared<rec::Reader>(rec::Reader::open(repeat_));
    if (teach_reader_->size() == 0 || repeat_reader_->size() == 0)
      throw std::runtime_error("groundtruth.tool: record " + (teach_reader_->size() == 0 ? teach_ : repeat_) + " has no frames");
    writer_ = std::make_unique<gt::MatchWriter>(output_, console_ ? &std::cout : nullptr);
    const int camera_width = teach_reader_->metadata().width;
    session_ = std::make_unique<gt::Session>(frames_of(teach_reader_, zoom_), frames_of(repeat_reader_, zoom_), opts_,
                                             [this, camera_width](gt::Match m) {
      if (zoom_ != 1.0) {  // back to camera pixels
        m.shift_px = static_cast<int>(std::lround(m.shift_px / zoom_));
        m.image_width = camera_width;
      }
      writer_->write(m);  // flushed line in the file, echo on the console
      std::lock_guard lk(mu_);
      matches_.push_back(m);
      cv_.notify_all();
    });
    thread_ = std::thread([this] { gui_loop(); });
  }
  bool produce(ProcessContext& ctx) override {
    std::unique_lock lk(mu_);
    cv_.wait_for(lk, std::chrono::milliseconds(50), [&] { return !matches_.empty() || finished_; });
    if (!error_.empty()) throw std::runtime_error(error_);
    if (!matches_.empty()) {
      const gt::Match m = matches_.front();
      matches_.pop_front();
      lk.unlock();
      ctx.out("match", dichflow::msgs::GroundTruthMatch{m.teach_frame, m.repeat_frame, m.shift_px, m.image_width});
      return true;
    }
    return !finished_ && !ctx.stop_requested();
  }
  void interrupt() override {
    std::lock_guard lk(mu_);
    quit_ = true;
    cv_.notify_all();
  }
  void stop() override {
    interrupt();
    if (thread_.joinable()) thread_.join();
    writer_.reset();
  }

 private:
  bool quit_requested() {
    std::lock_guard lk(mu_);
    return quit_;
  }
  // Next key: scripted (after key_delay) or from the window, polling so that a graph stop ends the wait.
  int next_key() {
    if (scripted_) {
      if (show_ && key_delay_ms_ > 0) cv::waitKeyEx(key_delay_ms_);
      else if (show_) cv::waitKeyEx(1);
      if (next_key_ >= keys_.size()) return 'q';
      return keys_[next_key_++];
    }
    while (!quit_requested()) {
      const int k = cv::waitKeyEx(50);
      if (k >= 0) return k;
      // Closing the window with the mouse means quit too.
      if (cv::getWindowProperty(window_, cv::WND_PROP_VISIBLE) < 1) return 27;
    }
    return 'q';
  }
  void gui_loop() {
    try {
      window_ = "ground truth: " + name_;
      if (show_) cv::namedWindow(window_, cv::WINDOW_AUTOSIZE);
      cv::Mat view;
      while (!session_->finished() && !quit_requested()) {
        view = session_->compose();
        if (show_) cv::imshow(window_, view);
        const int code = next_key();
        if (scripted_ && next_key_ >= keys_.size() && code == 'q' && !quit_requested() && next_key_ == keys_.size())
          dichflow::log_debug("groundtruth.tool: scripted keys ended");
        session_->handle(gt::normalise_key(code));
      }
      if (!snapshot_.empty() && !view.empty() && !cv::imwrite(snapshot_, view))
        dichflow::log_warn("groundtruth.tool: cannot write snapshot " + snapshot_);
      if (show_) {
        cv::destroyWindow(window_);
        cv::waitKey(1);
      }
      dichflow::log_info("groundtruth.tool: " + std::to_string(session_->recorded()) + " matches recorded in " + output_);
    } catch (const std::exception& e) {
      std::lock_guard lk(mu_);
      error_ = std::string("groundtruth.tool: ") + e.what();
    }
    std::lock_guard lk(mu_);
    finished_ = true;
    cv_.notify_all();
  }

  std::string teach_, repeat_, output_, keys_file_, window_mode_, snapshot_, name_, window_;
  gt::SessionOptions opts_;
  int key_delay_ms_ = 0;
  double zoom_ = 1.0;
  bool console_ = true, scripted_ = false, show_ = false;
  std::vector<int> keys_;
  std::size_t next_key_ = 0;
  std::shared_ptr<rec::Reader> teach_reader_, repeat_reader_;
  std::unique_ptr<gt::MatchWriter> writer_;
  std::unique_ptr<gt::Session> session_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<gt::Match> matches_;
  bool finished_ = false, quit_ = false;
  std::string error_;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "groundtruth", "1.0.0", "The ground-truth tool of thesis 4.2.3: match teach and repeat frames by hand") {
  registry.stage<Tool>();
}
