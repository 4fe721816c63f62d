// Off-screen rendering without a display.
//
// Why this exists: Debian's VTK 9.1 is built for X only (no VTK_OPENGL_HAS_OSMESA, no EGL), so every VTK render
// window wants an X server. We create the GL context ourselves with OSMesa (software Mesa, GL 4.5 core) and let a
// vtkGenericOpenGLRenderWindow render into whatever context is current.
//
// VTK loads GL entry points through GLEW, and Debian's GLEW is the GLX flavour: glewInit() fetches the GLX entry
// points with glXGetProcAddressARB and then asks for a current X display, the GLX version and the GLX extension
// string. With no X server that fails and VTK refuses to render. So this file defines those few glX functions:
// glXGetProcAddress[ARB] hands out OSMesa's GL functions (and our glX stand-ins), and the GLX queries answer
// "GLX 1.4, no extensions" for a dummy display. The executable's definitions take precedence over libGL's at dynamic
// link time because viz/CMakeLists.txt exports them from every executable that links rstdem_viz and forces this
// object file in (-u); libOSMesa is linked before libGL so the GL 1.x functions VTK calls directly are OSMesa's.
// Nothing in rstdem talks to X, so overriding these process-wide is harmless.
//
// If VTK is ever built with OSMesa or EGL, its own off-screen window is used instead and none of this is compiled.
#include "rstdem/viz/offscreen_context.hpp"

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkRenderingOpenGLConfigure.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>

#include <cstring>
#include <stdexcept>
#include <string>

#if defined(VTK_OPENGL_HAS_OSMESA) || defined(VTK_OPENGL_HAS_EGL)
#define RSTDEM_VTK_NATIVE_OFFSCREEN 1
#include <vtkRenderWindow.h>
#else
#define RSTDEM_VTK_NATIVE_OFFSCREEN 0
#include <GL/osmesa.h>
#include <vtkGenericOpenGLRenderWindow.h>
#endif

#if !RSTDEM_VTK_NATIVE_OFFSCREEN
// ---- GLX stand-ins for GLEW (see the file comment). Plain C symbols with the GLX signatures (opaque pointers).
extern "C" {
typedef void (*rstdem_gl_proc)(void);
typedef struct _XDisplay Display;
static char rstdem_dummy_display;  // any non-null address: GLEW only checks for NULL and passes it back to us

__attribute__((visibility("default"))) Display* glXGetCurrentDisplay(void) {
  return reinterpret_cast<Display*>(&rstdem_dummy_display);
}
__attribute__((visibility("default"))) int glXQueryVersion(Display*, int* major, int* minor) {
  if (major) *major = 1;
  if (minor) *minor = 4;
  return 1;
}
__attribute__((visibility("default"))) const char* glXGetClientString(Display*, int) { return ""; }
__attribute__((visibility("default"))) void* glXGetCurrentContext(void) {
  return reinterpret_cast<void*>(OSMesaGetCurrentContext());
}
__attribute__((visibility("default"))) rstdem_gl_proc glXGetProcAddressARB(const unsigned char* name) {
  const char* n = reinterpret_cast<const char*>(name);
  // GLEW resolves these through the pointer table, so they must come back as our stand-ins, not NULL.
  if (!std::strcmp(n, "glXGetCurrentDisplay")) return reinterpret_cast<rstdem_gl_proc>(&glXGetCurrentDisplay);
  if (!std::strcmp(n, "glXQueryVersion")) return reinterpret_cast<rstdem_gl_proc>(&glXQueryVersion);
  if (!std::strcmp(n, "glXGetClientString")) return reinterpret_cast<rstdem_gl_proc>(&glXGetClientString);
  if (!std::strcmp(n, "glXGetCurrentContext")) return reinterpret_cast<rstdem_gl_proc>(&glXGetCurrentContext);
  return reinterpret_cast<rstdem_gl_proc>(OSMesaGetProcAddress(n));
}
__attribute__((visibility("default"))) rstdem_gl_proc glXGetProcAddress(const unsigned char* name) {
  return glXGetProcAddressARB(name);
}
}  // extern "C"
#endif

namespace rstdem::viz {

#if RSTDEM_VTK_NATIVE_OFFSCREEN
struct OffscreenCanvas::Impl {
  int width, height;
  vtkSmartPointer<vtkRenderWindow> window;
};

OffscreenCanvas::OffscreenCanvas(int width, int height) : impl_(std::make_unique<Impl>()) {
  impl_->width = width;
  impl_->height = height;
  impl_->window = vtkSmartPointer<vtkRenderWindow>::New();
  impl_->window->SetOffScreenRendering(1);
  impl_->window->SetSize(width, height);
  impl_->window->SetMultiSamples(0);
}
OffscreenCanvas::~OffscreenCanvas() = default;
#else
struct OffscreenCanvas::Impl {
  int width = 0, height = 0;
  OSMesaContext context = nullptr;
  std::vector<unsigned char> buffer;  // the OSMesa default framebuffer (RGBA)
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window;
};

OffscreenCanvas::OffscreenCanvas(int width, int height) : impl_(std::make_unique<Impl>()) {
  if (width < 16 || height < 16 || width > 16384 || height > 16384)
    throw std::invalid_argument("image size " + std::to_string(width) + "x" + std::to_string(height) +
                                " px out of range 16..16384");
  impl_->width = width;
  impl_->height = height;
  // VTK 9.1 needs GL >= 3.2 core; OSMesa returns the highest version it supports at or above the request.
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 8,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                         OSMESA_CONTEXT_MINOR_VERSION, 2, 0};
  impl_->context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!impl_->context) throw std::runtime_error("OSMesaCreateContextAttribs failed (need Mesa with GL >= 3.2 core)");
  impl_->buffer.assign(static_cast<std::size_t>(width) * height * 4, 0);
  if (!OSMesaMakeCurrent(impl_->context, impl_->buffer.data(), GL_UNSIGNED_BYTE, width, height)) {
    OSMesaDestroyContext(impl_->context);
    throw std::runtime_error("OSMesaMakeCurrent failed");
  }
  auto& w = impl_->window;
  w = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  w->SetOwnContext(false);        // the context is ours; VTK must not try to create or destroy one
  w->SetIsCurrent(true);          // ... and it is already current
  w->SetReadyForRendering(true);
  w->SetFrameBlitModeToNoBlit();  // we read VTK's own framebuffer; no copy into the OSMesa buffer needed
  w->SetMultiSamples(0);          // reading back a multisampled framebuffer would need a resolve step
  w->SetSize(width, height);
  w->SetScreenSize(width, height);
  w->SetMapped(1);
  w->SetShowWindow(false);
}

OffscreenCanvas::~OffscreenCanvas() {
  if (!impl_) return;
  // GL resources held by VTK must be released while our context is still current.
  OSMesaMakeCurrent(impl_->context, impl_->buffer.data(), GL_UNSIGNED_BYTE, impl_->width, impl_->height);
  impl_->window->Finalize();
  impl_->window = nullptr;
  OSMesaDestroyContext(impl_->context);
}
#endif

vtkRenderWindow* OffscreenCanvas::window() { return impl_->window; }
int OffscreenCanvas::width() const { return impl_->width; }
int OffscreenCanvas::height() const { return impl_->height; }

Image OffscreenCanvas::render() {
#if !RSTDEM_VTK_NATIVE_OFFSCREEN
  // Several canvases may exist; make ours current before VTK touches GL.
  OSMesaMakeCurrent(impl_->context, impl_->buffer.data(), GL_UNSIGNED_BYTE, impl_->width, impl_->height);
#endif
  impl_->window->Render();
  vtkNew<vtkUnsignedCharArray> px;
  // Back buffer = VTK's render framebuffer, which holds the finished frame (no blit, see above).
  if (!impl_->window->GetPixelData(0, 0, impl_->width - 1, impl_->height - 1, 0, px.GetPointer(), 0))
    throw std::runtime_error("reading the rendered image back failed");
  Image img;
  img.width = impl_->width;
  img.height = impl_->height;
  img.rgb.resize(static_cast<std::size_t>(img.width) * img.height * 3);
  const unsigned char* src = px->GetPointer(0);
  const std::size_t row = static_cast<std::size_t>(img.width) * 3;
  for (int y = 0; y < img.height; ++y)  // GL rows are bottom-up
    std::memcpy(&img.rgb[static_cast<std::size_t>(img.height - 1 - y) * row], src + y * row, row);
  return img;
}

void write_png(const Image& image, const std::filesystem::path& file) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw std::invalid_argument("write_png: malformed image");
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  vtkNew<vtkImageData> data;
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<unsigned char*>(data->GetScalarPointer());
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  for (int y = 0; y < image.height; ++y)  // vtkImageData rows are bottom-up
    std::memcpy(dst + static_cast<std::size_t>(image.height - 1 - y) * row, &image.rgb[y * row], row);
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(file.string().c_str());
  writer->SetInputData(data);
  writer->Write();
  if (writer->GetErrorCode() != 0 || !std::filesystem::exists(file))
    throw std::runtime_error("cannot write PNG " + file.string());
}

Image read_png(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw std::runtime_error("no such PNG: " + file.string());
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(file.string().c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  int dims[3];
  data->GetDimensions(dims);
  const int nc = data->GetNumberOfScalarComponents();
  if (dims[0] <= 0 || dims[1] <= 0 || nc < 1) throw std::runtime_error("cannot read PNG " + file.string());
  Image img;
  img.width = dims[0];
  img.height = dims[1];
  img.rgb.resize(static_cast<std::size_t>(img.width) * img.height * 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c)
        img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3 + c] = static_cast<std::uint8_t>(
            data->GetScalarComponentAsDouble(x, img.height - 1 - y, 0, nc >= 3 ? c : 0));
  return img;
}

}  // namespace rstdem::viz
