#pragma once
// Off-screen OpenGL rendering without an X server (see viz/src/offscreen_context.cpp for the why and how).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

class vtkRenderWindow;

namespace rstdem::viz {

/// An RGB image, rows top to bottom (as in the PNG file).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3 bytes
  const std::uint8_t* pixel(int x, int y) const { return &rgb[(static_cast<std::size_t>(y) * width + x) * 3]; }
};

/// An OSMesa GL context (core profile >= 3.2) made current on a private buffer, and a VTK render window that
/// renders into it. One canvas per figure; not copyable; use from one thread. Needs no DISPLAY.
class OffscreenCanvas {
public:
  OffscreenCanvas(int width, int height);
  ~OffscreenCanvas();
  OffscreenCanvas(const OffscreenCanvas&) = delete;
  OffscreenCanvas& operator=(const OffscreenCanvas&) = delete;

  /// Attach renderers / context views to this window before calling render().
  vtkRenderWindow* window();
  /// Render the scene and read the colour buffer back.
  Image render();
  int width() const;
  int height() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Write an Image as PNG (creates parent folders). Throws std::runtime_error on failure.
void write_png(const Image& image, const std::filesystem::path& file);
/// Read a PNG into an Image (RGB; alpha dropped). Throws std::runtime_error on failure.
Image read_png(const std::filesystem::path& file);

}  // namespace rstdem::viz
