// The ground-truth tool of thesis section 4.2.3 without its window: every tau-th frame of one record (the
// anchor) is shown; the user picks the best-matching frame of the other record (UP/DOWN) and slides it
// horizontally over the anchor (LEFT/RIGHT) on a 50 % overlay; ENTER records (teach frame, repeat frame,
// shift). A front end only has to show compose() and feed normalise_key(cv::waitKeyEx()) to handle().
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace dichflow::groundtruth {

class GroundTruthError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// A random-access frame source, e.g. a record reader: frame(i) for 0 <= i < size.
struct FrameSource {
  std::size_t size = 0;
  std::function<cv::Mat(std::size_t)> frame;
  // The camera frame number of position i (a record's frames.csv frame_number); empty = the position itself.
  // Records made with only_while_moving skip frames, so the two differ, and the offline evaluation reads frame
  // numbers.
  std::function<std::int64_t(std::size_t)> number;
};

// One match. Frames are camera frame numbers (FrameSource::number of the chosen positions).
// shift_px, in camera pixels of an image image_width wide: the horizontal offset of the repeat image's content
// relative to the teach image's, positive when the repeat content lies to the RIGHT (the repeat view is
// turned left of the teach view). Rescale to another width w with shift_px * w / image_width.
struct Match {
  std::int64_t teach_frame = 0;
  std::int64_t repeat_frame = 0;
  int shift_px = 0;
  int image_width = 0;
  double shift_scaled(int width) const { return static_cast<double>(shift_px) * width / image_width; }
  bool operator==(const Match&) const = default;
};

enum class Key {
  None,       // nothing pressed (waitKey timeout) or a key without meaning here
  Up,         // next frame of the other record
  Down,       // previous frame of the other record
  PageUp,     // 10 frames forward
  PageDown,   // 10 frames back
  Left,       // slide the overlay left by the pixel step
  Right,      // slide the overlay right by the pixel step
  FastLeft,   // 10 steps
  FastRight,
  Enter,      // record the match, go to the next anchor frame
  Skip,       // next anchor frame without recording (no usable match)
  Quit,
};

// Maps raw cv::waitKeyEx() codes of the usual HighGUI back ends to keys:
//  - GTK / Qt on X11: X keysyms, arrows 65361..65364 (0xFF51..), keypad arrows 0xFF96..0xFF99, PgUp/PgDn
//    0xFF55/0xFF56, Return 0xFF0D, keypad Enter 0xFF8D, Escape 0xFF1B; GTK ORs modifier state (NumLock,
//    CapsLock...) into bits 16+, which are ignored.
//  - Win32: virtual-key code << 16 (up 2490368, down 2621440, left 2424832, right 2555904, PgUp/PgDn).
//  - Cocoa: NSUpArrowFunctionKey etc. (63232..63235, PgUp/PgDn 63276/63277).
//  - ASCII fallbacks: w/s = up/down, a/d = left/right, W/S = page up/down, A/D = fast left/right,
//    Enter 10/13, n or space = skip, q/Q or ESC (27) = quit.
// Use cv::waitKeyEx: plain cv::waitKey keeps only the low byte, where the arrows collide with letters.
Key normalise_key(int code);

struct SessionOptions {
  std::size_t tau = 5;               // anchor stride (thesis: every tau-th frame)
  int shift_step_px = 1;             // LEFT/RIGHT step, camera pixels
  bool anchor_is_teach = true;       // thesis: anchor = teach record, the user picks repeat frames
  std::size_t first_anchor = 0;      // start at this anchor index (resume a session)
  std::size_t first_other = 0;       // initial candidate in the other record
  double overlay_alpha = 0.5;        // weight of the slid image in the overlay
  bool legend = true;                // key legend strip under the overlay
};

// The tool's state machine. Deterministic: the same key sequence gives the same matches.
class Session {
public:
  using Sink = std::function<void(const Match&)>;
  Session(FrameSource teach, FrameSource repeat, SessionOptions options, Sink sink);

  // Applies one key. Returns false once the session is over (quit, or past the last anchor frame).
  bool handle(Key key);
  bool finished() const { return finished_; }

  std::size_t anchor_index() const { return anchor_; }   // index in the anchor record
  std::size_t other_index() const { return other_; }     // candidate index in the other record
  int slide_px() const { return slide_; }                 // displacement of the slid (other) image, + = right
  Match current_match() const;                            // what ENTER would record now
  std::size_t recorded() const { return recorded_; }

  // The overlay: anchor frame with the other frame slid by slide_px() blended over it (BGR, 8-bit), plus a
  // legend strip with the state and the keys when options.legend.
  cv::Mat compose() const;

private:
  const FrameSource& anchor_source() const { return options_.anchor_is_teach ? teach_ : repeat_; }
  const FrameSource& other_source() const { return options_.anchor_is_teach ? repeat_ : teach_; }
  void move_other(long delta);

  FrameSource teach_, repeat_;
  SessionOptions options_;
  Sink sink_;
  std::size_t anchor_ = 0;
  std::size_t other_ = 0;
  int slide_ = 0;
  int width_ = 0;
  std::size_t recorded_ = 0;
  bool finished_ = false;
};

// Writes matches as CSV (header "teach_frame,repeat_frame,shift_px,image_width"), one flushed line per match,
// and echoes a readable line to console when given. Appends to an existing file with the same header.
class MatchWriter {
public:
  explicit MatchWriter(const std::string& path, std::ostream* console = nullptr);
  ~MatchWriter();
  MatchWriter(MatchWriter&&) noexcept;
  MatchWriter& operator=(MatchWriter&&) noexcept;
  void write(const Match& match);
  Session::Sink sink();  // a callable bound to this writer (which must outlive the session)

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

inline constexpr const char* kGroundTruthHeader = "teach_frame,repeat_frame,shift_px,image_width";

// Reads a ground-truth file; throws GroundTruthError naming the line on a bad header or row.
std::vector<Match> read_ground_truth(const std::string& path);

}  // namespace dichflow::groundtruth
