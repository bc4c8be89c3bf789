#include "viz/offscreen.hpp"

#include <string>
#include <vector>

#include <GL/osmesa.h>
#include <vtkAutoInit.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "sim/fileio.hpp"

extern "C" int cohpack_osmesa_shim_linked();  // viz/osmesa_shim.cpp

// Register VTK's OpenGL implementations of the rendering classes (vtkRenderer, text, charts)
// here, in the file every renderer uses, rather than through CMake's vtk_module_autoinit.
VTK_MODULE_INIT(vtkRenderingOpenGL2);
VTK_MODULE_INIT(vtkRenderingFreeType);
VTK_MODULE_INIT(vtkRenderingContextOpenGL2);
VTK_MODULE_INIT(vtkInteractionStyle);  // vtkContextView makes an interactor, never used here

namespace cohpack::viz {

struct OffscreenContext::Impl {
  int width = 0, height = 0;
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window;
};

OffscreenContext::OffscreenContext(int width, int height) : impl_(std::make_unique<Impl>()) {
  (void)cohpack_osmesa_shim_linked();
  if (width < 1 || height < 1)
    throw OutputError("image size " + std::to_string(width) + " x " + std::to_string(height) +
                      " is not positive");
  impl_->width = width;
  impl_->height = height;
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         24,
                         OSMESA_STENCIL_BITS,
                         8,
                         OSMESA_PROFILE,
                         OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION,
                         3,
                         OSMESA_CONTEXT_MINOR_VERSION,
                         2,
                         0};
  impl_->ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!impl_->ctx)
    throw OutputError("cannot create an OSMesa OpenGL 3.2 core context for headless rendering");
  impl_->buffer.assign(std::size_t(width) * std::size_t(height) * 4, 0);
  if (!OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, width, height)) {
    OSMesaDestroyContext(impl_->ctx);
    throw OutputError("cannot make the OSMesa context current (" + std::to_string(width) + " x " +
                      std::to_string(height) + ")");
  }
  auto& win = impl_->window;
  win = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  win->SetSize(width, height);
  win->SetOffScreenRendering(1);
  win->SetReadyForRendering(true);
  win->SetIsCurrent(true);
  win->SetMultiSamples(0);
  win->SetAlphaBitPlanes(1);
}

OffscreenContext::~OffscreenContext() {
  // Release VTK's GL resources while the context is still current, then the context.
  OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, impl_->width,
                    impl_->height);
  impl_->window->Finalize();
  impl_->window = nullptr;
  OSMesaDestroyContext(impl_->ctx);
}

vtkGenericOpenGLRenderWindow* OffscreenContext::window() {
  return impl_->window;
}
int OffscreenContext::width() const {
  return impl_->width;
}
int OffscreenContext::height() const {
  return impl_->height;
}

vtkSmartPointer<vtkImageData> OffscreenContext::capture() {
  impl_->window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(impl_->window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();
  grab->Update();
  vtkSmartPointer<vtkImageData> image = vtkSmartPointer<vtkImageData>::New();
  image->DeepCopy(grab->GetOutput());
  return image;
}

void OffscreenContext::write_png(const std::filesystem::path& file) {
  viz::write_png(capture(), file);
}

void write_png(vtkImageData* image, const std::filesystem::path& file) {
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputData(image);
  writer->WriteToMemoryOn();
  writer->Write();
  vtkUnsignedCharArray* bytes = writer->GetResult();
  if (!bytes || bytes->GetNumberOfValues() == 0)
    throw OutputError("cannot encode the PNG image for " + file.string());
  const auto* data = reinterpret_cast<const char*>(bytes->GetPointer(0));
  const std::streamsize n = std::streamsize(bytes->GetNumberOfValues());
  write_file_atomic(file, [&](std::ostream& out) { out.write(data, n); });
}

}  // namespace cohpack::viz
