// cfitsio, loaded when a FITS file is first read or written, not at process start: the
// library brings libcurl, GnuTLS, Kerberos, LDAP and SSH with it (~28 shared libraries),
// which every `startrail` command would otherwise load and relocate at start-up whether it
// touches FITS or not. The cfitsio functions fits_io.cc calls are defined here with the
// declarations of fitsio.h (the compiler checks each definition against them) and forward to
// the library's own, looked up once with dlsym. A missing library is an Error on first use.
#include <dlfcn.h>
#include <fitsio.h>
#include <fmt/format.h>

#include <mutex>

#include "startrail/core/error.h"

namespace startrail {
namespace {

#define STARTRAIL_STR2(x) #x
#define STARTRAIL_STR(x) STARTRAIL_STR2(x)
constexpr const char* kCfitsioSoname = "libcfitsio.so." STARTRAIL_STR(CFITSIO_SONAME);

void* cfitsio_handle() {
  static void* handle = nullptr;
  static std::string error;
  static std::once_flag once;
  std::call_once(once, [] {
    handle = dlopen(kCfitsioSoname, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* e = dlerror();
      error = e ? e : "unknown error";
    }
  });
  if (!handle)
    throw Error(fmt::format("FITS support needs {} (cfitsio), which cannot be loaded: {}",
                            kCfitsioSoname, error));
  return handle;
}

void* cfitsio_symbol(const char* name) {
  void* f = dlsym(cfitsio_handle(), name);
  if (!f) throw Error(fmt::format("{} has no function {}", kCfitsioSoname, name));
  return f;
}

}  // namespace
}  // namespace startrail

// Defines `ret name params` as a call of the library's `name` with `args` (looked up once;
// function-local statics are initialised thread-safely).
#define STARTRAIL_CFITSIO_FORWARD(ret, name, params, args)                                        \
  extern "C" ret name params {                                                                    \
    static const auto fn = reinterpret_cast<decltype(&::name)>(startrail::cfitsio_symbol(#name)); \
    return fn args;                                                                               \
  }

STARTRAIL_CFITSIO_FORWARD(int, ffclos, (fitsfile * f, int* status), (f, status))
STARTRAIL_CFITSIO_FORWARD(void, ffcmsg, (void), ())
STARTRAIL_CFITSIO_FORWARD(int, ffcrim,
                          (fitsfile * f, int bitpix, int naxis, long* naxes, int* status),
                          (f, bitpix, naxis, naxes, status))
STARTRAIL_CFITSIO_FORWARD(int, ffdkinit, (fitsfile * *f, const char* name, int* status),
                          (f, name, status))
STARTRAIL_CFITSIO_FORWARD(int, ffdkopn, (fitsfile * *f, const char* name, int mode, int* status),
                          (f, name, mode, status))
STARTRAIL_CFITSIO_FORWARD(int, fffree, (void* value, int* status), (value, status))
STARTRAIL_CFITSIO_FORWARD(void, ffgerr, (int status, char* text), (status, text))
STARTRAIL_CFITSIO_FORWARD(int, ffghadll,
                          (fitsfile * f, LONGLONG* head, LONGLONG* data, LONGLONG* end,
                           int* status),
                          (f, head, data, end, status))
STARTRAIL_CFITSIO_FORWARD(int, ffghsp, (fitsfile * f, int* nexist, int* nmore, int* status),
                          (f, nexist, nmore, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgidm, (fitsfile * f, int* naxis, int* status), (f, naxis, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgiprll,
                          (fitsfile * f, int maxaxis, int* imgtype, int* naxis, LONGLONG* naxes,
                           int* status),
                          (f, maxaxis, imgtype, naxis, naxes, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgkls,
                          (fitsfile * f, const char* key, char** value, char* comm, int* status),
                          (f, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgky,
                          (fitsfile * f, int type, const char* key, void* value, char* comm,
                           int* status),
                          (f, type, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgkyn,
                          (fitsfile * f, int nkey, char* key, char* value, char* comm, int* status),
                          (f, nkey, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffgmsg, (char* message), (message))
STARTRAIL_CFITSIO_FORWARD(int, ffgpv,
                          (fitsfile * f, int type, LONGLONG first, LONGLONG n, void* nulval,
                           void* array, int* anynul, int* status),
                          (f, type, first, n, nulval, array, anynul, status))
STARTRAIL_CFITSIO_FORWARD(int, ffmahd, (fitsfile * f, int hdu, int* type, int* status),
                          (f, hdu, type, status))
STARTRAIL_CFITSIO_FORWARD(int, ffpkls,
                          (fitsfile * f, const char* key, const char* value, const char* comm,
                           int* status),
                          (f, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffpkyd,
                          (fitsfile * f, const char* key, double value, int decim, const char* comm,
                           int* status),
                          (f, key, value, decim, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffpkyj,
                          (fitsfile * f, const char* key, LONGLONG value, const char* comm,
                           int* status),
                          (f, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffpkyl,
                          (fitsfile * f, const char* key, int value, const char* comm, int* status),
                          (f, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffpkys,
                          (fitsfile * f, const char* key, const char* value, const char* comm,
                           int* status),
                          (f, key, value, comm, status))
STARTRAIL_CFITSIO_FORWARD(int, ffppr,
                          (fitsfile * f, int type, LONGLONG first, LONGLONG n, void* array,
                           int* status),
                          (f, type, first, n, array, status))
STARTRAIL_CFITSIO_FORWARD(int, ffthdu, (fitsfile * f, int* nhdu, int* status), (f, nhdu, status))
STARTRAIL_CFITSIO_FORWARD(int, fits_is_compressed_image, (fitsfile * f, int* status), (f, status))
