#include "sim/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>
#include <dlfcn.h>

#include <vector>

#include "absl/strings/str_cat.h"

namespace vicx::sim {
namespace {

// The GL libraries are opened at run time, never linked: MuJoCo's GL loader takes the first
// API it finds in the process, so merely having libEGL loaded breaks an OSMesa context. One
// process therefore uses one backend.
absl::StatusOr<void*> OpenLib(const char* lib) {
  void* h = dlopen(lib, RTLD_NOW | RTLD_GLOBAL);
  if (!h) return absl::UnavailableError(absl::StrCat("cannot load ", lib, ": ", dlerror()));
  return h;
}

template <typename F>
bool Load(void* lib, const char* name, F* out) {
  *out = reinterpret_cast<F>(dlsym(lib, name));
  return *out != nullptr;
}

struct OsmesaApi {
  decltype(&::OSMesaCreateContextExt) create = nullptr;
  decltype(&::OSMesaMakeCurrent) make_current = nullptr;
  decltype(&::OSMesaDestroyContext) destroy = nullptr;
};

absl::StatusOr<OsmesaApi> LoadOsmesa() {
  auto lib = OpenLib("libOSMesa.so.8");
  if (!lib.ok()) return lib.status();
  OsmesaApi api;
  if (!Load(*lib, "OSMesaCreateContextExt", &api.create) ||
      !Load(*lib, "OSMesaMakeCurrent", &api.make_current) ||
      !Load(*lib, "OSMesaDestroyContext", &api.destroy)) {
    return absl::UnavailableError("libOSMesa lacks the context functions");
  }
  return api;
}

struct EglApi {
  decltype(&::eglGetProcAddress) get_proc = nullptr;
  decltype(&::eglGetDisplay) get_display = nullptr;
  decltype(&::eglInitialize) initialize = nullptr;
  decltype(&::eglChooseConfig) choose_config = nullptr;
  decltype(&::eglBindAPI) bind_api = nullptr;
  decltype(&::eglCreateContext) create_context = nullptr;
  decltype(&::eglMakeCurrent) make_current = nullptr;
  decltype(&::eglDestroyContext) destroy_context = nullptr;
  decltype(&::eglTerminate) terminate = nullptr;
  decltype(&::eglGetError) get_error = nullptr;
};

absl::StatusOr<EglApi> LoadEgl() {
  auto lib = OpenLib("libEGL.so.1");
  if (!lib.ok()) return lib.status();
  EglApi a;
  if (!Load(*lib, "eglGetProcAddress", &a.get_proc) ||
      !Load(*lib, "eglGetDisplay", &a.get_display) || !Load(*lib, "eglInitialize", &a.initialize) ||
      !Load(*lib, "eglChooseConfig", &a.choose_config) || !Load(*lib, "eglBindAPI", &a.bind_api) ||
      !Load(*lib, "eglCreateContext", &a.create_context) ||
      !Load(*lib, "eglMakeCurrent", &a.make_current) ||
      !Load(*lib, "eglDestroyContext", &a.destroy_context) ||
      !Load(*lib, "eglTerminate", &a.terminate) || !Load(*lib, "eglGetError", &a.get_error)) {
    return absl::UnavailableError("libEGL lacks core functions");
  }
  return a;
}

class OsmesaContext : public GlContext {
 public:
  ~OsmesaContext() override {
    if (ctx_) api_.destroy(ctx_);
  }
  static absl::StatusOr<std::unique_ptr<GlContext>> Make(int w, int h) {
    auto api = LoadOsmesa();
    if (!api.ok()) return api.status();
    auto c = std::unique_ptr<OsmesaContext>(new OsmesaContext());
    c->api_ = *api;
    c->ctx_ = c->api_.create(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!c->ctx_) return absl::UnavailableError("OSMesaCreateContextExt failed");
    // MuJoCo draws into its own framebuffer object; this window buffer only has to exist.
    c->w_ = w;
    c->h_ = h;
    c->buffer_.resize(size_t(w) * h * 4);
    if (absl::Status st = c->MakeCurrent(); !st.ok()) return st;
    return std::unique_ptr<GlContext>(std::move(c));
  }
  absl::Status MakeCurrent() override {
    if (!api_.make_current(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, w_, h_)) {
      return absl::UnavailableError("OSMesaMakeCurrent failed");
    }
    return absl::OkStatus();
  }
  void Release() override { api_.make_current(nullptr, nullptr, 0, 0, 0); }

 private:
  OsmesaContext() = default;
  OsmesaApi api_;
  OSMesaContext ctx_ = nullptr;
  std::vector<unsigned char> buffer_;
  int w_ = 0, h_ = 0;
};

class EglContext : public GlContext {
 public:
  ~EglContext() override {
    if (display_ != EGL_NO_DISPLAY) {
      api_.make_current(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      if (ctx_ != EGL_NO_CONTEXT) api_.destroy_context(display_, ctx_);
      api_.terminate(display_);
    }
  }
  static absl::StatusOr<std::unique_ptr<GlContext>> Make() {
    auto api = LoadEgl();
    if (!api.ok()) return api.status();
    auto c = std::unique_ptr<EglContext>(new EglContext());
    c->api_ = *api;
    const EglApi& a = c->api_;
    // Prefer Mesa's surfaceless platform: no X server and no device node needed.
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(a.get_proc("eglGetPlatformDisplayEXT"));
    EGLDisplay dpy = EGL_NO_DISPLAY;
    if (get_platform_display) {
      dpy = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    }
    if (dpy == EGL_NO_DISPLAY) dpy = a.get_display(EGL_DEFAULT_DISPLAY);
    if (dpy == EGL_NO_DISPLAY) return absl::UnavailableError("EGL: no display");
    EGLint major, minor;
    if (!a.initialize(dpy, &major, &minor)) {
      return absl::UnavailableError(
          absl::StrCat("eglInitialize failed (0x", absl::Hex(a.get_error()), ")"));
    }
    c->display_ = dpy;
    const EGLint attr[] = {EGL_RED_SIZE,
                           8,
                           EGL_GREEN_SIZE,
                           8,
                           EGL_BLUE_SIZE,
                           8,
                           EGL_ALPHA_SIZE,
                           8,
                           EGL_DEPTH_SIZE,
                           24,
                           EGL_STENCIL_SIZE,
                           8,
                           EGL_SURFACE_TYPE,
                           EGL_PBUFFER_BIT,
                           EGL_RENDERABLE_TYPE,
                           EGL_OPENGL_BIT,
                           EGL_NONE};
    EGLConfig cfg;
    EGLint n = 0;
    if (!a.choose_config(dpy, attr, &cfg, 1, &n) || n < 1) {
      return absl::UnavailableError("EGL: no suitable config");
    }
    if (!a.bind_api(EGL_OPENGL_API)) return absl::UnavailableError("EGL: cannot bind OpenGL");
    c->ctx_ = a.create_context(dpy, cfg, EGL_NO_CONTEXT, nullptr);
    if (c->ctx_ == EGL_NO_CONTEXT) return absl::UnavailableError("EGL: cannot create a context");
    if (absl::Status st = c->MakeCurrent(); !st.ok()) return st;
    return std::unique_ptr<GlContext>(std::move(c));
  }
  absl::Status MakeCurrent() override {
    if (!api_.make_current(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx_)) {
      return absl::UnavailableError("eglMakeCurrent (surfaceless) failed");
    }
    return absl::OkStatus();
  }
  void Release() override {
    api_.make_current(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }

 private:
  EglContext() = default;
  EglApi api_;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext ctx_ = EGL_NO_CONTEXT;
};

}  // namespace

absl::StatusOr<GlBackend> ParseGlBackend(const std::string& name) {
  if (name == "osmesa") return GlBackend::kOsmesa;
  if (name == "egl") return GlBackend::kEgl;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown GL backend '", name, "' (known: osmesa, egl)"));
}

const char* GlBackendName(GlBackend b) { return b == GlBackend::kOsmesa ? "osmesa" : "egl"; }

std::unique_lock<std::mutex> LockGl(GlBackend backend) {
  static std::mutex* const osmesa = new std::mutex;  // never destroyed: renderers may outlive main
  if (backend == GlBackend::kOsmesa) return std::unique_lock<std::mutex>(*osmesa);
  return std::unique_lock<std::mutex>();
}

absl::StatusOr<std::unique_ptr<GlContext>> GlContext::Create(GlBackend backend, int width,
                                                             int height) {
  if (backend == GlBackend::kOsmesa) return OsmesaContext::Make(width, height);
  return EglContext::Make();
}

}  // namespace vicx::sim
