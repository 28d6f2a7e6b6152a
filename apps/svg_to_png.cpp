#include "apps/svg_to_png.h"

#include <cairo.h>
#include <librsvg/rsvg.h>

#include <cctype>
#include <cmath>
#include <memory>

#include "host/errors.h"

namespace hetsim {
namespace {

struct GObjectUnref {
  void operator()(RsvgHandle* handle) const { g_object_unref(handle); }
};
struct SurfaceDestroy {
  void operator()(cairo_surface_t* surface) const { cairo_surface_destroy(surface); }
};
struct CairoDestroy {
  void operator()(cairo_t* cr) const { cairo_destroy(cr); }
};

// The GError's message without its trailing newline, freeing it.
std::string take_message(GError* error) {
  std::string message = error ? error->message : "unknown librsvg error";
  if (error) g_error_free(error);
  while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back()))) message.pop_back();
  return message;
}

// cairo's PNG writer's sink: into the OutputFile, a failed write kept for
// the caller (cairo only learns that one failed).
struct PngSink {
  OutputFile* out;
  std::string error;
};

cairo_status_t write_png_bytes(void* closure, const unsigned char* data, unsigned int length) {
  PngSink& sink = *static_cast<PngSink*>(closure);
  try {
    sink.out->write(std::string_view(reinterpret_cast<const char*>(data), length));
    return CAIRO_STATUS_SUCCESS;
  } catch (const Error& e) {
    sink.error = e.what();
    return CAIRO_STATUS_WRITE_ERROR;
  }
}

}  // namespace

void write_svg_as_png(const std::string& svg, OutputFile& out) {
  const std::string cannot = "cannot write '" + out.path() + "': ";
  GError* error = nullptr;
  const std::unique_ptr<RsvgHandle, GObjectUnref> handle(
      rsvg_handle_new_from_data(reinterpret_cast<const guint8*>(svg.data()), svg.size(), &error));
  if (!handle) throw Error(cannot + "the SVG does not parse: " + take_message(error));
  double width = 0.0, height = 0.0;
  if (!rsvg_handle_get_intrinsic_size_in_pixels(handle.get(), &width, &height) || width < 1.0 || height < 1.0)
    throw Error(cannot + "the SVG has no width and height in pixels");

  const std::unique_ptr<cairo_surface_t, SurfaceDestroy> surface(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, int(std::ceil(width)), int(std::ceil(height))));
  if (const cairo_status_t status = cairo_surface_status(surface.get()); status != CAIRO_STATUS_SUCCESS)
    throw Error(cannot + cairo_status_to_string(status));
  {
    const std::unique_ptr<cairo_t, CairoDestroy> cr(cairo_create(surface.get()));
    const RsvgRectangle viewport = {0.0, 0.0, width, height};
    if (!rsvg_handle_render_document(handle.get(), cr.get(), &viewport, &error))
      throw Error(cannot + "librsvg cannot draw the SVG: " + take_message(error));
  }
  PngSink sink{&out, ""};
  if (const cairo_status_t status = cairo_surface_write_to_png_stream(surface.get(), write_png_bytes, &sink);
      status != CAIRO_STATUS_SUCCESS)
    throw Error(sink.error.empty() ? cannot + cairo_status_to_string(status) : sink.error);
}

void svg_to_png(const std::string& svg, const std::string& png_path) {
  OutputFile out(png_path);
  write_svg_as_png(svg, out);
  out.commit();
}

}  // namespace hetsim
