#include "viz/movie.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>

#include <ogg/ogg.h>
#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkOggTheoraWriter.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>

#include "sim/fileio.hpp"
#include "sim/memory.hpp"
#include "viz/offscreen.hpp"
#include "viz/render.hpp"
#include "viz/vtk_output.hpp"

extern char** environ;

namespace cohpack::viz {

namespace fs = std::filesystem;

namespace {

// Collects the first error message VTK reports through an object's ErrorEvent, instead of
// letting it print to stderr.
struct VtkErrors {
  std::string first;
  vtkNew<vtkCallbackCommand> callback;
  VtkErrors() {
    callback->SetClientData(&first);
    callback->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
      auto* text = static_cast<std::string*>(client);
      if (call && text->empty()) *text = static_cast<const char*>(call);
    });
  }
  void watch(vtkObject* o) { o->AddObserver(vtkCommand::ErrorEvent, callback); }
};

}  // namespace

std::vector<SeriesFrame> read_pvd(const fs::path& pvd) {
  if (const std::string why = unreadable_data_file(pvd); !why.empty())
    throw InputError(pvd.string() + ": " + why);
  vtkNew<vtkXMLDataParser> parser;
  VtkErrors errors;
  errors.watch(parser);
  parser->SetFileName(pvd.c_str());
  if (!parser->Parse())
    throw InputError(pvd.string() + ": not well-formed XML" +
                     (errors.first.empty() ? std::string() : " (" + errors.first + ")"));
  vtkXMLDataElement* root = parser->GetRootElement();
  vtkXMLDataElement* collection =
      root && root->GetName() && std::string(root->GetName()) == "VTKFile"
          ? root->FindNestedElementWithName("Collection")
          : nullptr;
  if (!collection)
    throw InputError(pvd.string() +
                     ": not a VTK collection (.pvd): no <VTKFile> with a <Collection>");
  std::vector<SeriesFrame> frames;
  for (int i = 0; i < collection->GetNumberOfNestedElements(); ++i) {
    vtkXMLDataElement* e = collection->GetNestedElement(i);
    if (!e->GetName() || std::string(e->GetName()) != "DataSet") continue;
    const char* file = e->GetAttribute("file");
    if (!file || !*file)
      throw InputError(pvd.string() + ": DataSet entry " + std::to_string(frames.size() + 1) +
                       " has no file");
    SeriesFrame f;
    e->GetScalarAttribute("timestep", f.time);
    f.file = fs::path(file).is_absolute() ? fs::path(file) : pvd.parent_path() / file;
    frames.push_back(std::move(f));
  }
  return frames;
}

MovieFormat movie_format(const fs::path& file, const std::string& flag) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".ogv" || ext == ".ogg") return MovieFormat::OggTheora;
  if (ext == ".mp4") return MovieFormat::Mp4;
  throw InputError(flag + " " + file.string() +
                   ": expected a movie file ending in .ogv (Ogg/Theora) or .mp4 (H.264, needs "
                   "ffmpeg on the PATH)");
}

namespace {

// ---- what every frame shares ------------------------------------------------------------------

// One camera and one colour range for the whole series.
struct SeriesView {
  Box box;                        // of the first frame
  double top = 0;                 // the highest bed top of the series [m]
  std::array<double, 2> range{};  // the colour range
};

std::string array_names(vtkPolyData* pd) {
  std::string names;
  for (int k = 0; k < pd->GetPointData()->GetNumberOfArrays(); ++k)
    if (const char* nm = pd->GetPointData()->GetArrayName(k))
      names += (names.empty() ? "" : ", ") + std::string(nm);
  return names;
}

// A frame of the series, checked: a cohpack particle frame holding the array.
vtkSmartPointer<vtkPolyData> read_series_frame(const SeriesFrame& f, const std::string& color_by) {
  vtkSmartPointer<vtkPolyData> pd = read_vtp(f.file);
  if (!pd->GetPointData()->GetArray("radius"))
    throw InputError(f.file.string() +
                     " is not a cohpack particle frame: it has no point array 'radius'");
  if (!pd->GetPointData()->GetArray(color_by.c_str()))
    throw InputError(f.file.string() + " has no point array '" + color_by +
                     "' to colour by (its arrays: " + array_names(pd) + ")");
  return pd;
}

double percentile(std::vector<double>& v, double q) {
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

// Reads every frame once: the colour range from the values of all of them (every `stride`-th
// particle, so that at most ~2e6 values are held), the camera height from the highest bed top.
SeriesView scan_series(const std::vector<SeriesFrame>& frames, const std::string& color_by) {
  constexpr double kMaxSamples = 2e6;
  SeriesView view;
  std::vector<double> values;
  std::size_t stride = 1;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const vtkSmartPointer<vtkPolyData> pd = read_series_frame(frames[k], color_by);
    const vtkIdType n = pd->GetNumberOfPoints();
    if (k == 0) {
      view.box = frame_box(pd);
      stride =
          std::size_t(std::max(1.0, std::ceil(double(n) * double(frames.size()) / kMaxSamples)));
    }
    vtkDataArray* a = pd->GetPointData()->GetArray(color_by.c_str());
    vtkDataArray* radius = pd->GetPointData()->GetArray("radius");
    const int nc = a->GetNumberOfComponents();
    for (vtkIdType i = 0; i < n; ++i) {
      double x[3];
      pd->GetPoint(i, x);
      view.top = std::max(view.top, x[2] + radius->GetTuple1(i));
      if (std::size_t(i) % stride != 0) continue;
      double v = 0;
      if (nc == 1) {
        v = a->GetComponent(i, 0);
      } else {
        for (int c = 0; c < nc; ++c) v += a->GetComponent(i, c) * a->GetComponent(i, c);
        v = std::sqrt(v);
      }
      if (std::isfinite(v)) values.push_back(v);
    }
  }
  if (!(view.top > 0) || view.top > view.box.lz) view.top = view.box.lz;
  if (!values.empty()) view.range = {percentile(values, 0.01), percentile(values, 0.99)};
  return view;
}

std::string frame_caption(const SeriesFrame& f, vtkPolyData* pd, std::size_t k, std::size_t n) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "t = %.4g s    N = %lld    frame %zu of %zu\ncolours: the 1st to 99th percentile "
                "over all %zu frames",
                f.time, static_cast<long long>(pd->GetNumberOfPoints()), k + 1, n, n);
  return buf;
}

// ---- encoders ---------------------------------------------------------------------------------

class Encoder {
 public:
  virtual ~Encoder() = default;
  virtual void add(vtkImageData* rgb) = 0;
  virtual void finish() = 0;
};

// The number of Theora data packets (one per frame) in an Ogg file: what a decoder will show.
std::size_t theora_frames(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  ogg_sync_state sync;
  ogg_sync_init(&sync);
  ogg_stream_state stream;
  bool have_stream = false;
  std::size_t packets = 0;
  for (;;) {
    char* buf = ogg_sync_buffer(&sync, 65536);
    in.read(buf, 65536);
    const std::streamsize got = in.gcount();
    ogg_sync_wrote(&sync, long(got));
    ogg_page page;
    while (ogg_sync_pageout(&sync, &page) == 1) {
      if (!have_stream) {
        ogg_stream_init(&stream, ogg_page_serialno(&page));
        have_stream = true;
      }
      if (ogg_page_serialno(&page) != stream.serialno) continue;
      ogg_stream_pagein(&stream, &page);
      ogg_packet packet;
      while (ogg_stream_packetout(&stream, &packet) == 1)
        if (packet.bytes == 0 || !(packet.packet[0] & 0x80)) ++packets;  // not a header
    }
    if (got == 0) break;
  }
  if (have_stream) ogg_stream_clear(&stream);
  ogg_sync_clear(&sync);
  return packets;
}

// vtkOggTheoraWriter, 4:2:0 chroma (what players expect), at its middle quality setting.
class TheoraEncoder : public Encoder {
 public:
  TheoraEncoder(fs::path file, fs::path tmp, int fps)
      : file_(std::move(file)), tmp_(std::move(tmp)) {
    errors_.watch(writer_);
    writer_->SetFileName(tmp_.c_str());
    writer_->SetRate(fps);
    writer_->SetQuality(1);
    writer_->SetSubsampling(1);
  }
  void add(vtkImageData* rgb) override {
    writer_->SetInputData(rgb);
    if (frames_ == 0) writer_->Start();
    writer_->Write();
    ++frames_;
    check();
  }
  void finish() override {
    if (frames_ > 0) writer_->End();
    check();
    const std::size_t written = theora_frames(tmp_);
    if (written != frames_)
      throw OutputError("cannot write " + file_.string() + ": the encoded movie holds " +
                        std::to_string(written) + " of its " + std::to_string(frames_) +
                        " frames (is the disk full?)");
  }

 private:
  void check() {
    if (writer_->GetError() || !errors_.first.empty())
      throw OutputError("cannot write " + file_.string() + ": the Ogg/Theora encoder failed" +
                        (errors_.first.empty() ? std::string() : " (" + errors_.first + ")"));
  }
  fs::path file_, tmp_;
  vtkNew<vtkOggTheoraWriter> writer_;
  VtkErrors errors_;
  std::size_t frames_ = 0;
};

// The first executable `name` in the folders of PATH, or an empty path.
fs::path find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t at = 0;
  while (at <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', at), dirs.size());
    const fs::path candidate = fs::path(end > at ? dirs.substr(at, end - at) : ".") / name;
    struct stat st {};
    if (::stat(candidate.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
        ::access(candidate.c_str(), X_OK) == 0)
      return candidate;
    at = end + 1;
  }
  return {};
}

// ffmpeg reading raw RGB frames from a pipe and writing H.264 (yuv420p, what players expect)
// in an MP4 container.
class FfmpegEncoder : public Encoder {
 public:
  FfmpegEncoder(const fs::path& ffmpeg, fs::path file, const fs::path& tmp, const MovieOptions& o)
      : file_(std::move(file)), width_(o.width), height_(o.height) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0)
      throw OutputError("cannot write " + file_.string() + ": no pipe to ffmpeg (" +
                        std::strerror(errno) + ")");
    const std::string size = std::to_string(o.width) + "x" + std::to_string(o.height);
    const std::string fps = std::to_string(o.fps);
    std::vector<std::string> args = {ffmpeg.string(),
                                     "-hide_banner",
                                     "-loglevel",
                                     "error",
                                     "-y",
                                     "-f",
                                     "rawvideo",
                                     "-pix_fmt",
                                     "rgb24",
                                     "-video_size",
                                     size,
                                     "-framerate",
                                     fps,
                                     "-i",
                                     "-",
                                     "-an",
                                     "-pix_fmt",
                                     "yuv420p",
                                     "-movflags",
                                     "+faststart",
                                     "-f",
                                     "mp4",
                                     tmp.string()};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
    const int rc = posix_spawn(&pid_, ffmpeg.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[0]);
    if (rc != 0) {
      ::close(fds[1]);
      pid_ = -1;
      throw OutputError("cannot write " + file_.string() + ": cannot start " + ffmpeg.string() +
                        " (" + std::strerror(rc) + ")");
    }
    fd_ = fds[1];
  }
  ~FfmpegEncoder() override {
    if (fd_ >= 0) ::close(fd_);
    if (pid_ > 0) {  // stopped early by an error: ffmpeg sees the end of its input and exits
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  void add(vtkImageData* rgb) override {
    // Top row first, as rawvideo expects (VTK images start at the bottom).
    const auto* p = static_cast<const unsigned char*>(rgb->GetScalarPointer());
    const std::size_t row = std::size_t(width_) * 3;
    for (int y = height_ - 1; y >= 0; --y) write_all(p + std::size_t(y) * row, row);
  }
  void finish() override {
    ::close(fd_);
    fd_ = -1;
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      throw OutputError("cannot write " + file_.string() + ": ffmpeg failed (" +
                        (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                           : std::string("killed by a signal")) +
                        "; its messages are above)");
  }

 private:
  void write_all(const unsigned char* data, std::size_t n) {
    while (n > 0) {
      const ssize_t w = ::write(fd_, data, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0)
        throw OutputError("cannot write " + file_.string() +
                          ": ffmpeg stopped reading its input (" + std::strerror(errno) + ")");
      data += w;
      n -= std::size_t(w);
    }
  }
  fs::path file_;
  int width_, height_;
  pid_t pid_ = -1;
  int fd_ = -1;
};

// Removes the temporary unless it was renamed into place.
struct TempFile {
  fs::path path;
  bool keep = false;
  ~TempFile() {
    std::error_code ec;
    if (!keep) fs::remove(path, ec);
  }
};

void check_options(const MovieOptions& o) {
  if (o.fps < 1 || o.fps > 120)
    throw InputError("--fps " + std::to_string(o.fps) +
                     ": expected a whole number of frames per "
                     "second in 1..120");
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192 || o.width % 2 != 0 ||
      o.height % 2 != 0)
    throw InputError("--size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                     ": a movie needs an even width and height in 16..8192 pixels");
}

}  // namespace

MovieResult write_movie(const fs::path& out_dir, const fs::path& file_arg, const MovieOptions& o,
                        const MovieProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  if (!fs::is_directory(out_dir, ec)) throw InputError(out_dir.string() + ": no such run folder");
  const fs::path pvd = out_dir / "particles.pvd";
  if (!fs::exists(pvd, ec))
    throw InputError(pvd.string() +
                     ": missing; the movie is made of the particle frames it lists (a run with "
                     "[output] frames = false writes none)");
  const std::vector<SeriesFrame> frames = read_pvd(pvd);
  if (frames.empty()) throw InputError(pvd.string() + ": lists no frame");
  const fs::path file = file_arg.empty() ? out_dir / "renders" / "movie.ogv" : file_arg;
  const MovieFormat format = movie_format(file);
  check_options(o);
  fs::path ffmpeg;
  if (format == MovieFormat::Mp4) {
    ffmpeg = find_on_path("ffmpeg");
    if (ffmpeg.empty())
      throw InputError("-o " + file.string() +
                       ": an .mp4 movie is encoded by ffmpeg, and there is no ffmpeg on the PATH "
                       "(install it, e.g. apt-get install ffmpeg, or write .ogv)");
  }

  // The output, checked before any frame is rendered: the temporary the movie is encoded into.
  if (file_arg.empty()) ensure_directory(file.parent_path());
  TempFile tmp{temp_beside(file)};
  {
    const int fd = ::open(tmp.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw OutputError("cannot write " + file.string() + ": " + std::strerror(errno));
    ::close(fd);
  }

  const SeriesView view = scan_series(frames, o.color_by);
  std::unique_ptr<Encoder> encoder;
  if (format == MovieFormat::Mp4)
    encoder = std::make_unique<FfmpegEncoder>(ffmpeg, file, tmp.path, o);
  else
    encoder = std::make_unique<TheoraEncoder>(file, tmp.path, o.fps);
  RenderOptions ro;
  ro.color_by = o.color_by;
  ro.width = o.width;
  ro.height = o.height;
  ro.ssao = o.ssao;
  ro.color_range = view.range;
  ro.view_top = view.top;
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  OffscreenContext context(o.width, o.height);  // one for all frames: shaders compiled once
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const vtkSmartPointer<vtkPolyData> pd = read_series_frame(frames[k], o.color_by);
    ro.caption = frame_caption(frames[k], pd, k, frames.size());
    encoder->add(render_particles_image(pd, view.box, ro, &context));
    if (progress) progress(k + 1, frames.size(), elapsed());
  }
  encoder->finish();
  encoder.reset();

  fs::rename(tmp.path, file, ec);
  if (ec) throw OutputError("cannot write " + file.string() + ": " + ec.message());
  tmp.keep = true;
  MovieResult r;
  r.file = file;
  r.frames = frames.size();
  r.bytes = fs::file_size(file, ec);
  r.seconds = elapsed();
  return r;
}

std::optional<MovieResult> write_run_movie(const Scene& scene, const fs::path& out_dir,
                                           const MovieProgress& progress) {
  const OutputConfig& cfg = scene.output;
  if (!cfg.movie || !cfg.frames || !cfg.snapshots) return std::nullopt;
  const fs::path pvd = out_dir / "particles.pvd";
  std::error_code ec;
  if (!fs::exists(pvd, ec) || read_pvd(pvd).size() < 2) return std::nullopt;
  MovieOptions o;
  o.color_by = cfg.color_by;
  o.width = cfg.image_width & ~1;
  o.height = cfg.image_height & ~1;
  o.ssao = false;  // it would double the movie's cost; `cohpack movie` renders one with it
  return write_movie(out_dir, out_dir / "renders" / "settling.ogv", o, progress);
}

}  // namespace cohpack::viz
