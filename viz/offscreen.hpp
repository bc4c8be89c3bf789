#pragma once
// A headless OpenGL context (OSMesa, no X server) wrapped in a VTK render window.
#include <filesystem>
#include <memory>

#include <vtkSmartPointer.h>

class vtkGenericOpenGLRenderWindow;
class vtkImageData;

namespace cohpack::viz {

// An OSMesa context made current on its own RGBA buffer, and a vtkGenericOpenGLRenderWindow of
// the same size that renders into it. Add renderers to window(), call render() or
// write_png(). One context per image; keep VTK objects that used it alive no longer than it.
// Throws OutputError when OSMesa cannot create a context.
class OffscreenContext {
 public:
  OffscreenContext(int width, int height);
  ~OffscreenContext();
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  vtkGenericOpenGLRenderWindow* window();
  int width() const;
  int height() const;
  // Render the window and read the image back (RGB, 8 bit).
  vtkSmartPointer<vtkImageData> capture();
  // Render and write a PNG atomically; throws OutputError naming the file.
  void write_png(const std::filesystem::path& file);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Write an RGB(A) image as PNG, atomically (temporary + rename). Throws OutputError.
void write_png(vtkImageData* image, const std::filesystem::path& file);

}  // namespace cohpack::viz
