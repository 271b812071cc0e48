#include "dichflow/record/video.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <mutex>
#include <type_traits>
#include <vector>

// jpeglib.h needs FILE and size_t declared before it.
#include <jpeglib.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include "dichflow/record/record.hpp"

namespace fs = std::filesystem;

namespace dichflow::record {

namespace {

// FFmpeg is loaded when the first video is opened, not with the plugin: its libraries and theirs (codecs, TLS, SVG,
// ICU...) cost ~20 MB of RSS, which a graph reading records only should not pay (docs/performance.md). The
// sonames are those of the headers compiled against, so the structures' layouts agree.
struct FFmpeg {
  decltype(&::avformat_open_input) avformat_open_input = nullptr;
  decltype(&::avformat_find_stream_info) avformat_find_stream_info = nullptr;
  decltype(&::av_find_best_stream) av_find_best_stream = nullptr;
  decltype(&::av_read_frame) av_read_frame = nullptr;
  decltype(&::avformat_close_input) avformat_close_input = nullptr;
  decltype(&::avcodec_find_decoder) avcodec_find_decoder = nullptr;
  decltype(&::avcodec_alloc_context3) avcodec_alloc_context3 = nullptr;
  decltype(&::avcodec_parameters_to_context) avcodec_parameters_to_context = nullptr;
  decltype(&::avcodec_open2) avcodec_open2 = nullptr;
  decltype(&::avcodec_free_context) avcodec_free_context = nullptr;
  decltype(&::avcodec_send_packet) avcodec_send_packet = nullptr;
  decltype(&::avcodec_receive_frame) avcodec_receive_frame = nullptr;
  decltype(&::av_packet_alloc) av_packet_alloc = nullptr;
  decltype(&::av_packet_free) av_packet_free = nullptr;
  decltype(&::av_packet_unref) av_packet_unref = nullptr;
  decltype(&::avcodec_get_name) avcodec_get_name = nullptr;
  decltype(&::av_frame_alloc) av_frame_alloc = nullptr;
  decltype(&::av_frame_free) av_frame_free = nullptr;
  decltype(&::av_strerror) av_strerror = nullptr;
  decltype(&::sws_getCachedContext) sws_getCachedContext = nullptr;
  decltype(&::sws_scale) sws_scale = nullptr;
  decltype(&::sws_freeContext) sws_freeContext = nullptr;
  std::string error;  // why it could not be loaded ("" = loaded)
};

#define DICHFLOW_SONAME(lib, major) "lib" lib ".so." DICHFLOW_STR(major)
#define DICHFLOW_STR(x) DICHFLOW_STR2(x)
#define DICHFLOW_STR2(x) #x

const FFmpeg& ff() {
  static const FFmpeg loaded = [] {
    FFmpeg f;
    auto open = [&](const char* soname) -> void* {
      void* h = ::dlopen(soname, RTLD_NOW | RTLD_LOCAL);
      if (!h && f.error.empty()) f.error = std::string("cannot load ") + soname + ": " + ::dlerror();
      return h;
    };
    void* util = open(DICHFLOW_SONAME("avutil", LIBAVUTIL_VERSION_MAJOR));
    void* codec = open(DICHFLOW_SONAME("avcodec", LIBAVCODEC_VERSION_MAJOR));
    void* format = open(DICHFLOW_SONAME("avformat", LIBAVFORMAT_VERSION_MAJOR));
    void* scale = open(DICHFLOW_SONAME("swscale", LIBSWSCALE_VERSION_MAJOR));
    if (!f.error.empty()) return f;
    auto get = [&](void* h, const char* name, auto& fn) {
      fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(::dlsym(h, name));
      if (!fn && f.error.empty()) f.error = std::string("FFmpeg has no function ") + name;
    };
    get(format, "avformat_open_input", f.avformat_open_input);
    get(format, "avformat_find_stream_info", f.avformat_find_stream_info);
    get(format, "av_find_best_stream", f.av_find_best_stream);
    get(format, "av_read_frame", f.av_read_frame);
    get(format, "avformat_close_input", f.avformat_close_input);
    get(codec, "avcodec_find_decoder", f.avcodec_find_decoder);
    get(codec, "avcodec_alloc_context3", f.avcodec_alloc_context3);
    get(codec, "avcodec_parameters_to_context", f.avcodec_parameters_to_context);
    get(codec, "avcodec_open2", f.avcodec_open2);
    get(codec, "avcodec_free_context", f.avcodec_free_context);
    get(codec, "avcodec_send_packet", f.avcodec_send_packet);
    get(codec, "avcodec_receive_frame", f.avcodec_receive_frame);
    get(codec, "av_packet_alloc", f.av_packet_alloc);
    get(codec, "av_packet_free", f.av_packet_free);
    get(codec, "av_packet_unref", f.av_packet_unref);
    get(codec, "avcodec_get_name", f.avcodec_get_name);
    get(util, "av_frame_alloc", f.av_frame_alloc);
    get(util, "av_frame_free", f.av_frame_free);
    get(util, "av_strerror", f.av_strerror);
    get(scale, "sws_getCachedContext", f.sws_getCachedContext);
    get(scale, "sws_scale", f.sws_scale);
    get(scale, "sws_freeContext", f.sws_freeContext);
    return f;
  }();
  if (!loaded.error.empty())
    throw RecordError(ErrorKind::BadInput, "videos need FFmpeg's libraries (Debian: libavformat59 libavcodec59 libswscale6): " + loaded.error);
  return loaded;
}

}  // namespace


bool is_video_file(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

namespace {

std::string av_error_text(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  ff().av_strerror(code, buf, sizeof buf);
  return buf;
}

// Digest of the frames' bytes: four multiply-xor lanes over 8-byte words (several GB/s, so a 50 MB video costs
// ~10 ms at open). Tells an edited video from its old cache; not a defence against an adversary.
class Digest {
 public:
  void add(const std::uint8_t* p, std::size_t n) {
    std::size_t i = 0;
    for (; i + 32 <= n; i += 32) {
      std::uint64_t w[4];
      std::memcpy(w, p + i, 32);
      for (int k = 0; k < 4; ++k) lane_[k] = step(lane_[k], w[k]);
    }
    std::uint64_t tail = n;
    for (; i < n; ++i) tail = step(tail, p[i]);
    lane_[0] = step(lane_[0], tail);
  }
  std::uint64_t value() const {
    std::uint64_t h = 0x51ED270B7A1F3C29ULL;
    for (std::uint64_t l : lane_) h = step(h, l);
    return h;
  }

 private:
  static std::uint64_t step(std::uint64_t acc, std::uint64_t w) {
    acc ^= w * 0x9FB21C651E98DF25ULL;
    acc = (acc << 27) | (acc >> 37);
    return acc * 0xD6E8FEB86659FD93ULL + 0x632BE59BD9B4E019ULL;
  }
  std::uint64_t lane_[4] = {1, 2, 3, 4};
};

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char text[JMSG_LENGTH_MAX];
};

// libjpeg's default error handler calls exit(): jump back to the caller instead (no C++ exception may cross
// libjpeg's C frames).
void jpeg_error_exit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->text);
  std::longjmp(err->jump, 1);
}
void jpeg_quiet(j_common_ptr, int) {}  // corrupt-data warnings: the frame still decodes

// A frame of another size than the stream's: refused, never rescaled or replaced by a stale frame (a difference image
// of frames of two sizes is not a difference of views).
std::string resolution_change(int w, int h, int width, int height) {
  return "its resolution changes mid-stream: this frame is " + std::to_string(w) + "x" + std::to_string(h) + ", the stream " +
         std::to_string(width) + "x" + std::to_string(height) + " (convert the video to one size first, e.g. ffmpeg -i IN -vf scale=" +
         std::to_string(width) + ":" + std::to_string(height) + " OUT)";
}

// Decodes one JPEG image into out (CV_8UC1 or CV_8UC3 of width x height). Returns "" or why it failed.
std::string decode_jpeg(const std::uint8_t* data, std::size_t size, int width, int height, VideoReader::Pixels pixels,
                        cv::Mat& out) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_quiet;
  err.text[0] = '\0';
  // Everything the longjmp may skip over is declared before setjmp and holds no C++ resources.
  const int type = pixels == VideoReader::Pixels::luminance ? CV_8UC1 : CV_8UC3;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return err.text[0] ? std::string(err.text) : std::string("libjpeg error");
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
  if (jpeg_read_header(&cinfo, TRUE) != JPEG_HEADER_OK) {
    jpeg_destroy_decompress(&cinfo);
    return "no JPEG image";
  }
  if (static_cast<int>(cinfo.image_width) != width || static_cast<int>(cinfo.image_height) != height) {
    const std::string why = resolution_change(static_cast<int>(cinfo.image_width), static_cast<int>(cinfo.image_height), width, height);
    jpeg_destroy_decompress(&cinfo);
    return why;
  }
  cinfo.out_color_space = pixels == VideoReader::Pixels::luminance ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  out.create(height, width, type);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW rows[16];
    const int n = std::min<int>(16, static_cast<int>(cinfo.output_height - cinfo.output_scanline));
    for (int r = 0; r < n; ++r) rows[r] = out.ptr<std::uint8_t>(static_cast<int>(cinfo.output_scanline) + r);
    jpeg_read_scanlines(&cinfo, rows, static_cast<JDIMENSION>(n));
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return "";
}

struct Packet {
  std::int64_t pos;
  std::int32_t size;
};

// An MJPEG stream in a plain RIFF AVI (what cameras and cv::VideoWriter's MJPG write), indexed without FFmpeg: the
// frames' chunks in the 'movi' list are the JPEG images themselves. Anything else -- OpenDML files over 1 GB
// (AVIX), other codecs, empty chunks (dropped frames), damage -- returns false and FFmpeg reads the file.
struct AviIndex {
  int width = 0, height = 0;
  double fps = 0;
  std::vector<Packet> packets;
};

bool index_mjpeg_avi(int fd, std::uint64_t file_size, AviIndex& out) {
  auto read = [&](std::uint64_t at, void* dst, std::size_t n) {
    return at + n <= file_size && ::pread(fd, dst, n, static_cast<off_t>(at)) == static_cast<ssize_t>(n);
  };
  auto u32 = [](const unsigned char* p) { return static_cast<std::uint32_t>(p[0] | (p[1] << 8) | (p[2] << 16)) | (static_cast<std::uint32_t>(p[3]) << 24); };
  auto is = [](const unsigned char* p, const char* id) { return std::memcmp(p, id, 4) == 0; };
  unsigned char h[12];
  if (!read(0, h, 12) || !is(h, "RIFF") || !is(h + 8, "AVI ")) return false;
  const std::uint64_t riff_end = 8 + static_cast<std::uint64_t>(u32(h + 4));
  if (riff_end > file_size || file_size - riff_end > 8) return false;  // a second RIFF (AVIX) follows: OpenDML
  int video_stream = -1, stream = -1;
  std::uint32_t scale = 0, rate = 0;
  std::uint64_t movi_begin = 0, movi_end = 0;
  // Walks the chunks of [begin, end): the header list's streams, and where the movi list lies.
  std::function<bool(std::uint64_t, std::uint64_t)> walk = [&](std::uint64_t at, std::uint64_t end) -> bool {
    while (at + 8 <= end) {
      unsigned char c[12];
      if (!read(at, c, 8)) return false;
      const std::uint64_t size = u32(c + 4), next = at + 8 + size + (size & 1);
      if (next > end + 1) return false;  // a chunk past its list: damaged
      if (is(c, "LIST")) {
        if (size < 4 || !read(at + 8, c + 8, 4)) return false;
        if (is(c + 8, "movi")) {
          movi_begin = at + 12;
          movi_end = at + 8 + size;
        } else if (is(c + 8, "hdrl") || is(c + 8, "strl")) {
          if (is(c + 8, "strl")) ++stream;
          if (!walk(at + 12, at + 8 + size)) return false;
        }
      } else if (is(c, "strh") && size >= 36) {
        unsigned char sh[36];
        if (!read(at + 8, sh, 36)) return false;
        if (is(sh, "vids") && video_stream < 0) {
          video_stream = stream;
          scale = u32(sh + 20);
          rate = u32(sh + 24);
        }
      } else if (is(c, "strf") && size >= 20 && stream == video_stream && out.width == 0) {
        unsigned char bi[20];
        if (!read(at + 8, bi, 20)) return false;
        if (!is(bi + 16, "MJPG") && !is(bi + 16, "mjpg")) return false;
        out.width = static_cast<int>(u32(bi + 4));
        out.height = std::abs(static_cast<int>(u32(bi + 8)));
      }
      at = next;
    }
    return true;
  };
  if (!walk(12, riff_end) || video_stream < 0 || video_stream > 99 || out.width <= 0 || out.height <= 0 || movi_begin == 0) return false;
  if (scale > 0 && rate > 0) out.fps = static_cast<double>(rate) / scale;
  char dc[5], db[5];
  std::snprintf(dc, sizeof dc, "%02ddc", video_stream);
  std::snprintf(db, sizeof db, "%02ddb", video_stream);
  std::function<bool(std::uint64_t, std::uint64_t)> frames = [&](std::uint64_t at, std::uint64_t end) -> bool {
    while (at + 8 <= end) {
      unsigned char c[12];
      if (!read(at, c, 8)) return false;
      const std::uint64_t size = u32(c + 4);
      if (at + 8 + size > end) return false;
      if (is(c, "LIST")) {
        if (size < 4 || !read(at + 8, c + 8, 4)) return false;
        if (is(c + 8, "rec ") && !frames(at + 12, at + 8 + size)) return false;
      } else if (is(c, dc) || is(c, db)) {
        if (size == 0 || size > (1u << 30)) return false;  // a dropped frame: FFmpeg knows what to make of it
        out.packets.push_back({static_cast<std::int64_t>(at + 8), static_cast<std::int32_t>(size)});
      }
      at += 8 + size + (size & 1);
    }
    return true;
  };
  return frames(movi_begin, movi_end) && !out.packets.empty();
}

}  // namespace

struct VideoReader::Impl {
  std::string path;
  std::string codec;
  int width = 0, height = 0;
  double fps = 30.0;
  std::vector<double> stamps;
  std::vector<Packet> packets;  // in file order (random access only)
  std::uint64_t digest = 0;
  std::uintmax_t file_size = 0;
  std::int64_t mtime_ns = 0;
  bool random = false;
  int fd = -1;

  // In-order decoding (libavcodec): one decoder, one caller at a time.
  mutable std::mutex mutex;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVPacket* pkt = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  mutable std::int64_t decoded = -1;  // index of the frame in `frame`
  bool flushing = false;

  ~Impl() {
    if (fd >= 0) ::close(fd);
    close_decoder();
  }
  void close_decoder() {
    if (sws) ff().sws_freeContext(sws);
    if (frame) ff().av_frame_free(&frame);
    if (pkt) ff().av_packet_free(&pkt);
    if (dec) ff().avcodec_free_context(&dec);
    if (fmt) ff().avformat_close_input(&fmt);
    sws = nullptr;
  }

  [[noreturn]] void fail(ErrorKind kind, const std::string& why) const {
    throw RecordError(kind, "video " + path + ": " + why);
  }

  void open_decoder() {
    close_decoder();
    int rc = ff().avformat_open_input(&fmt, path.c_str(), nullptr, nullptr);
    if (rc < 0) fail(ErrorKind::BadInput, "FFmpeg cannot open it (" + av_error_text(rc) + ")");
    if ((rc = ff().avformat_find_stream_info(fmt, nullptr)) < 0) fail(ErrorKind::BadInput, "no stream information (" + av_error_text(rc) + ")");
    stream = ff().av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
    if (stream < 0) fail(ErrorKind::BadInput, "it holds no video stream");
    const AVCodecParameters* par = fmt->streams[stream]->codecpar;
    const AVCodec* codec_ptr = ff().avcodec_find_decoder(par->codec_id);
    if (!codec_ptr) fail(ErrorKind::BadInput, std::string("FFmpeg has no decoder for its codec ") + ff().avcodec_get_name(par->codec_id));
    dec = ff().avcodec_alloc_context3(codec_ptr);
    ff().avcodec_parameters_to_context(dec, par);
    dec->thread_count = 1;  // the graph's other stages use the cores
    if ((rc = ff().avcodec_open2(dec, codec_ptr, nullptr)) < 0) fail(ErrorKind::BadInput, "cannot open its decoder (" + av_error_text(rc) + ")");
    pkt = ff().av_packet_alloc();
    frame = ff().av_frame_alloc();
    decoded = -1;
    flushing = false;
  }

  // Decodes the next frame into `frame`; false at the end of the stream.
  bool decode_next() {
    for (;;) {
      const int rc = ff().avcodec_receive_frame(dec, frame);
      if (rc == 0) {
        ++decoded;
        return true;
      }
      if (rc == AVERROR_EOF) return false;
      if (rc != AVERROR(EAGAIN)) fail(ErrorKind::CorruptFrame, "frame " + std::to_string(decoded + 1) + " does not decode (" + av_error_text(rc) + ")");
      if (flushing) return false;
      const int r = ff().av_read_frame(fmt, pkt);
      if (r < 0) {
        flushing = true;
        ff().avcodec_send_packet(dec, nullptr);
        continue;
      }
      if (pkt->stream_index == stream) {
        const int s = ff().avcodec_send_packet(dec, pkt);
        if (s < 0 && s != AVERROR(EAGAIN))
          fail(ErrorKind::CorruptFrame, "frame " + std::to_string(decoded + 1) + " does not decode (" + av_error_text(s) + ")");
      }
      ff().av_packet_unref(pkt);
    }
  }

  void convert(cv::Mat& out, Pixels pixels) {
    const AVPixelFormat to = pixels == Pixels::luminance ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR24;
    if (frame->width != width || frame->height != height)
      fail(ErrorKind::CorruptFrame, "frame " + std::to_string(decoded) + ": " + resolution_change(frame->width, frame->height, width, height));
    sws = ff().sws_getCachedContext(sws, width, height, static_cast<AVPixelFormat>(frame->format), width, height, to, SWS_BILINEAR,
                               nullptr, nullptr, nullptr);
    if (!sws) fail(ErrorKind::BadInput, "libswscale cannot convert its pixel format");
    out.create(height, width, pixels == Pixels::luminance ? CV_8UC1 : CV_8UC3);
    std::uint8_t* dst[4] = {out.data, nullptr, nullptr, nullptr};
    int dst_stride[4] = {static_cast<int>(out.step[0]), 0, 0, 0};
    ff().sws_scale(sws, frame->data, frame->linesize, 0, height, dst, dst_stride);
  }
};

VideoReader::VideoReader() : impl_(std::make_unique<Impl>()) {}
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;
VideoReader::~VideoReader() = default;

VideoReader VideoReader::open(const std::string& path) {
  VideoReader v;
  Impl& m = *v.impl_;
  m.path = path;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw RecordError(ErrorKind::MissingFile, "cannot open video " + path + ": no such file");
  if (!fs::is_regular_file(path, ec)) m.fail(ErrorKind::BadInput, "not a regular file");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) m.fail(ErrorKind::Io, std::string("cannot stat it: ") + std::strerror(errno));
  if (st.st_size == 0) m.fail(ErrorKind::BadInput, "the file is empty");
  m.file_size = static_cast<std::uintmax_t>(st.st_size);
  m.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;

  // An MJPEG AVI is indexed here and decoded by libjpeg: FFmpeg is not even loaded.
  m.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (m.fd < 0) m.fail(ErrorKind::Io, std::string("cannot open it: ") + std::strerror(errno));
  AviIndex avi;
  if (index_mjpeg_avi(m.fd, m.file_size, avi)) {
    m.width = avi.width;
    m.height = avi.height;
    if (avi.fps > 0 && avi.fps < 1000) m.fps = avi.fps;
    m.packets = std::move(avi.packets);
    m.stamps.resize(m.packets.size());
    for (std::size_t i = 0; i < m.stamps.size(); ++i) m.stamps[i] = static_cast<double>(i) / m.fps;
    m.random = true;
    cv::Mat probe;
    try {
      v.frame(0, probe, Pixels::luminance);
    } catch (const RecordError&) {
      m.random = false;  // not JPEG after all: FFmpeg's turn
    }
    if (m.random) {
      // The digest of the frames' bytes, read once (~50 MB for 1200 640x480 frames, from the page cache when warm).
      Digest digest;
      std::vector<std::uint8_t> bytes;
      for (const Packet& p : m.packets) {
        bytes.resize(static_cast<std::size_t>(p.size));
        if (::pread(m.fd, bytes.data(), bytes.size(), static_cast<off_t>(p.pos)) != static_cast<ssize_t>(bytes.size()))
          m.fail(ErrorKind::Io, "cannot read its frames");
        digest.add(bytes.data(), bytes.size());
      }
      m.digest = digest.value();
      m.codec = "mjpeg (AVI indexed here, libjpeg-turbo, random access)";
      return v;
    }
    m.packets.clear();
    m.stamps.clear();
  }
  ::close(m.fd);
  m.fd = -1;

  // One demux pass: frame count, timestamps, positions and the digest, without decoding.
  m.open_decoder();
  const AVStream* s = m.fmt->streams[m.stream];
  m.width = s->codecpar->width;
  m.height = s->codecpar->height;
  if (m.width <= 0 || m.height <= 0) m.fail(ErrorKind::BadInput, "its video stream has no frame size");
  const AVRational rate = s->avg_frame_rate.num > 0 ? s->avg_frame_rate : s->r_frame_rate;
  if (rate.num > 0 && rate.den > 0 && av_q2d(rate) < 1000) m.fps = av_q2d(rate);
  const bool mjpeg = s->codecpar->codec_id == AV_CODEC_ID_MJPEG;
  m.codec = ff().avcodec_get_name(s->codecpar->codec_id);
  std::vector<std::int64_t> pts;
  bool positions = true;
  Digest digest;
  while (ff().av_read_frame(m.fmt, m.pkt) >= 0) {
    if (m.pkt->stream_index == m.stream) {
      digest.add(m.pkt->data, static_cast<std::size_t>(m.pkt->size));
      pts.push_back(m.pkt->pts != AV_NOPTS_VALUE ? m.pkt->pts : m.pkt->dts);
      if (m.pkt->pos < 0 || !(m.pkt->flags & AV_PKT_FLAG_KEY)) positions = false;
      m.packets.push_back({m.pkt->pos, m.pkt->size});
    }
    ff().av_packet_unref(m.pkt);
  }
  if (m.packets.empty()) m.fail(ErrorKind::BadInput, "its video stream holds no frame");
  m.digest = digest.value();
  // Presentation order: packets come in decode order (B-frames), decoded frames leave in timestamp order.
  const bool timed = std::none_of(pts.begin(), pts.end(), [](std::int64_t p) { return p == AV_NOPTS_VALUE; });
  m.stamps.resize(pts.size());
  if (timed) {
    std::sort(pts.begin(), pts.end());
    const double tb = av_q2d(s->time_base);
    for (std::size_t i = 0; i < pts.size(); ++i) m.stamps[i] = static_cast<double>(pts[i] - pts[0]) * tb;
  }
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!timed || (i > 0 && m.stamps[i] <= m.stamps[i - 1])) m.stamps[i] = timed ? m.stamps[i - 1] + 1e-6 : static_cast<double>(i) / m.fps;

  if (mjpeg && positions) {
    // Random access when libjpeg decodes the first frame where the demuxer says it lies (else: libavcodec).
    m.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (m.fd < 0) m.fail(ErrorKind::Io, std::string("cannot open it: ") + std::strerror(errno));
    m.random = true;
    cv::Mat probe;
    try {
      v.frame(0, probe, Pixels::luminance);
    } catch (const RecordError&) {
      m.random = false;
    }
  }
  if (m.random) {
    m.close_decoder();
    m.codec += " (libjpeg-turbo, random access)";
  } else {
    m.packets.clear();
    m.open_decoder();  // from the start again, for in-order decoding
    if (!m.decode_next()) m.fail(ErrorKind::CorruptFrame, "its first frame does not decode");
    m.codec += " (libavcodec, in order)";
  }
  return v;
}

const std::string& VideoReader::path() const { return impl_->path; }
std::size_t VideoReader::size() const { return impl_->stamps.size(); }
int VideoReader::width() const { return impl_->width; }
int VideoReader::height() const { return impl_->height; }
double VideoReader::fps() const { return impl_->fps; }
double VideoReader::stamp(std::size_t i) const { return impl_->stamps.at(i); }
std::string VideoReader::decoder() const { return impl_->codec; }
bool VideoReader::random_access() const { return impl_->random; }
std::uint64_t VideoReader::content_digest() const { return impl_->digest; }

std::string VideoReader::identity() const {
  const Impl& m = *impl_;
  char digest[17];
  std::snprintf(digest, sizeof digest, "%016llx", static_cast<unsigned long long>(m.digest));
  return "video:" + fs::weakly_canonical(m.path).string() + ":bytes=" + std::to_string(m.file_size) + ":mtime_ns=" +
         std::to_string(m.mtime_ns) + ":frames=" + std::to_string(size()) + ":digest=" + digest;
}

void VideoReader::frame(std::size_t i, cv::Mat& out, Pixels pixels) const {
  Impl& m = *impl_;
  if (i >= size()) m.fail(ErrorKind::BadInput, "frame " + std::to_string(i) + " of " + std::to_string(size()));
  if (m.random) {
    // Each thread keeps one read buffer (the frames of a video are all about the same size).
    thread_local std::vector<std::uint8_t> bytes;
    const Packet& p = m.packets[i];
    bytes.resize(static_cast<std::size_t>(p.size));
    std::size_t got = 0;
    while (got < bytes.size()) {
      const ssize_t n = ::pread(m.fd, bytes.data() + got, bytes.size() - got, static_cast<off_t>(p.pos + static_cast<std::int64_t>(got)));
      if (n <= 0) m.fail(ErrorKind::Io, "cannot read frame " + std::to_string(i) + (n < 0 ? std::string(": ") + std::strerror(errno) : ": the file ends early"));
      got += static_cast<std::size_t>(n);
    }
    const std::string why = decode_jpeg(bytes.data(), bytes.size(), m.width, m.height, pixels, out);
    if (!why.empty())
      m.fail(ErrorKind::CorruptFrame, "frame " + std::to_string(i) + (why.rfind("its resolution", 0) == 0 ? ": " + why : " does not decode as JPEG (" + why + ")"));
    return;
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  if (static_cast<std::int64_t>(i) < m.decoded)
    m.fail(ErrorKind::BadInput, "frame " + std::to_string(i) + " asked after frame " + std::to_string(m.decoded) + ": this " + m.codec +
                                    " stream is decoded in order only");
  while (m.decoded < static_cast<std::int64_t>(i))
    if (!m.decode_next())
      m.fail(ErrorKind::CorruptFrame, "only " + std::to_string(m.decoded + 1) + " of its " + std::to_string(size()) + " frames decode");
  m.convert(out, pixels);
}

}  // namespace dichflow::record
