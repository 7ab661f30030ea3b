// libtiff, loaded when a TIFF file is first read, not at process start: with it come libwebp,
// libzstd, liblzma, libLerc (C++), libjbig and libdeflate, which every `startrail` command
// would otherwise map and relocate at start-up (≈ 2.5 ms of each process) whether it reads a
// TIFF or not. As image/cfitsio_lazy.cc does for cfitsio: the libtiff functions tiff_io.cc
// calls are defined here with tiffio.h's declarations (the compiler checks each against them)
// and forward to the library's own, looked up once with dlsym; the variadic TIFFGetField and
// TIFFGetFieldDefaulted forward to their va_list forms. A missing library is an Error on first
// use.
#include <dlfcn.h>
#include <fmt/format.h>
#include <tiffio.h>

#include <cstdarg>
#include <mutex>
#include <string>

#include "startrail/core/error.h"

#ifndef STARTRAIL_TIFF_SONAME
#error "STARTRAIL_TIFF_SONAME (e.g. \"libtiff.so.6\") comes from src/startrail/CMakeLists.txt"
#endif

namespace startrail {
namespace {

void* tiff_handle() {
  static void* handle = nullptr;
  static std::string error;
  static std::once_flag once;
  std::call_once(once, [] {
    handle = dlopen(STARTRAIL_TIFF_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* e = dlerror();
      error = e ? e : "unknown error";
    }
  });
  if (!handle)
    throw Error(fmt::format("TIFF support needs {} (libtiff), which cannot be loaded: {}",
                            STARTRAIL_TIFF_SONAME, error));
  return handle;
}

void* tiff_symbol(const char* name) {
  void* f = dlsym(tiff_handle(), name);
  if (!f) throw Error(fmt::format("{} has no function {}", STARTRAIL_TIFF_SONAME, name));
  return f;
}

}  // namespace
}  // namespace startrail

// Defines `ret name params` as a call of the library's `name` with `args` (looked up once;
// function-local statics are initialised thread-safely).
#define STARTRAIL_TIFF_FORWARD(ret, name, params, args)                                        \
  extern "C" ret name params {                                                                 \
    static const auto fn = reinterpret_cast<decltype(&::name)>(startrail::tiff_symbol(#name)); \
    return fn args;                                                                            \
  }

STARTRAIL_TIFF_FORWARD(void, TIFFClose, (TIFF * t), (t))
STARTRAIL_TIFF_FORWARD(int, TIFFVGetField, (TIFF * t, uint32_t tag, va_list ap), (t, tag, ap))
STARTRAIL_TIFF_FORWARD(int, TIFFVGetFieldDefaulted, (TIFF * t, uint32_t tag, va_list ap),
                       (t, tag, ap))
STARTRAIL_TIFF_FORWARD(tmsize_t, TIFFStripSize, (TIFF * t), (t))
STARTRAIL_TIFF_FORWARD(tmsize_t, TIFFTileSize, (TIFF * t), (t))
STARTRAIL_TIFF_FORWARD(int, TIFFIsTiled, (TIFF * t), (t))
STARTRAIL_TIFF_FORWARD(TIFFOpenOptions*, TIFFOpenOptionsAlloc, (void), ())
STARTRAIL_TIFF_FORWARD(void, TIFFOpenOptionsFree, (TIFFOpenOptions * o), (o))
STARTRAIL_TIFF_FORWARD(void, TIFFOpenOptionsSetMaxSingleMemAlloc,
                       (TIFFOpenOptions * o, tmsize_t max_single_mem_alloc),
                       (o, max_single_mem_alloc))
STARTRAIL_TIFF_FORWARD(void, TIFFOpenOptionsSetErrorHandlerExtR,
                       (TIFFOpenOptions * o, TIFFErrorHandlerExtR handler, void* user),
                       (o, handler, user))
STARTRAIL_TIFF_FORWARD(void, TIFFOpenOptionsSetWarningHandlerExtR,
                       (TIFFOpenOptions * o, TIFFErrorHandlerExtR handler, void* user),
                       (o, handler, user))
STARTRAIL_TIFF_FORWARD(TIFF*, TIFFClientOpenExt,
                       (const char* name, const char* mode, thandle_t h, TIFFReadWriteProc rd,
                        TIFFReadWriteProc wr, TIFFSeekProc seek, TIFFCloseProc close,
                        TIFFSizeProc size, TIFFMapFileProc map, TIFFUnmapFileProc unmap,
                        TIFFOpenOptions* o),
                       (name, mode, h, rd, wr, seek, close, size, map, unmap, o))
STARTRAIL_TIFF_FORWARD(tmsize_t, TIFFReadTile,
                       (TIFF * t, void* buf, uint32_t x, uint32_t y, uint32_t z, uint16_t s),
                       (t, buf, x, y, z, s))
STARTRAIL_TIFF_FORWARD(tmsize_t, TIFFReadEncodedStrip,
                       (TIFF * t, uint32_t strip, void* buf, tmsize_t size), (t, strip, buf, size))

extern "C" int TIFFGetField(TIFF* t, uint32_t tag, ...) {
  va_list ap;
  va_start(ap, tag);
  const int r = TIFFVGetField(t, tag, ap);
  va_end(ap);
  return r;
}

extern "C" int TIFFGetFieldDefaulted(TIFF* t, uint32_t tag, ...) {
  va_list ap;
  va_start(ap, tag);
  const int r = TIFFVGetFieldDefaulted(t, tag, ap);
  va_end(ap);
  return r;
}
