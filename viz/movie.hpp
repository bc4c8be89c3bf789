#pragma once
// Movies of a run: every frame of OUTDIR/particles.pvd rendered with one fixed camera and one
// colour range, encoded as Ogg/Theora (vtkOggTheoraWriter) or, through ffmpeg, as MP4. No VTK
// headers needed to include this one.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace cohpack::viz {

// One entry of a .pvd collection: the frame's time and its file, resolved against the .pvd's
// folder.
struct SeriesFrame {
  double time = 0;
  std::filesystem::path file;
};
// The DataSet entries of a .pvd, in order. Throws InputError naming the file when it is missing,
// not a VTK collection, or an entry has no file.
std::vector<SeriesFrame> read_pvd(const std::filesystem::path& pvd);

enum class MovieFormat {
  OggTheora,  // .ogv (or .ogg): vtkOggTheoraWriter, always available
  Mp4,        // .mp4: H.264 through ffmpeg, which must be on the PATH
};
// The format a file name asks for; InputError naming `flag` and the name for any other ending.
MovieFormat movie_format(const std::filesystem::path& file, const std::string& flag = "-o");

struct MovieOptions {
  std::string color_by = "pressure";  // a point array of the frames
  int fps = 10;                       // frames per second, 1..120
  int width = 1200, height = 900;     // [px], each even (the chroma is stored at half size)
  bool ssao = true;                   // ambient occlusion (viz/render.hpp)
};

// Frames done of total, and the seconds since the first.
using MovieProgress = std::function<void(std::size_t done, std::size_t total, double seconds)>;

struct MovieResult {
  std::filesystem::path file;
  std::size_t frames = 0;
  std::uintmax_t bytes = 0;
  double seconds = 0;  // wall time of reading, rendering and encoding
};

// `cohpack movie OUTDIR [-o FILE] [--color-by ARRAY] [--fps N] [--size WxH] [--no-ssao]`: every
// frame of out_dir/particles.pvd, in its order, into `file` (empty: out_dir/renders/movie.ogv,
// the folder created), rendered like renders/final.png but with one
// camera for all of them (set from the box and the highest bed top of the series, not fitted
// per frame) and one colour range (the 1st to 99th percentile of the array over all particles of
// all frames, so that a few extreme particles or a brief impact do not wash out the rest; values
// beyond it get the end colours), written through a temporary beside it renamed into
// place, so an earlier movie stays whole until the new one is complete. Throws InputError (no
// such folder, no particles.pvd, a listed frame missing or without the array, a bad file
// ending, size or fps, .mp4 without ffmpeg on the PATH) before anything is written, and
// OutputError naming the file when it cannot be written (ffmpeg failing included). MP4 frames
// go to ffmpeg through a pipe: a closed pipe must give EPIPE, so SIGPIPE must be ignored.
MovieResult write_movie(const std::filesystem::path& out_dir, const std::filesystem::path& file,
                        const MovieOptions& options, const MovieProgress& progress = {});

// The run's settling movie, out_dir/renders/settling.ogv, at the scene's color_by and image
// size (rounded down to even), 10 frames per second, without ambient occlusion (which would
// double its cost): written when [output] movie, frames
// and snapshots are on and particles.pvd lists at least 2 frames; nullopt (nothing written)
// otherwise.
std::optional<MovieResult> write_run_movie(const Scene& scene, const std::filesystem::path& out_dir,
                                           const MovieProgress& progress = {});

}  // namespace cohpack::viz
