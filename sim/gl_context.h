// Headless OpenGL contexts for offscreen rendering: OSMesa (default) or EGL.
//
// MuJoCo renders into its own offscreen framebuffer once a context is current; this module only
// creates and owns that context. OSMesa works everywhere Mesa is installed; EGL can use a GPU
// driver where one exists (on these machines it is Mesa's software rasteriser too).
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"

namespace vicx::sim {

enum class GlBackend { kOsmesa, kEgl };

absl::StatusOr<GlBackend> ParseGlBackend(const std::string& name);
const char* GlBackendName(GlBackend b);

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual absl::Status MakeCurrent() = 0;
  // Unbinds the context from the calling thread. A context may be current on one thread only:
  // code that hands a renderer to another thread (a server's request threads) releases it
  // first, or the next MakeCurrent elsewhere is undefined behaviour (a crash in OSMesa).
  virtual void Release() = 0;
  static absl::StatusOr<std::unique_ptr<GlContext>> Create(GlBackend backend, int width,
                                                           int height);
};

// Held around every GL call of a backend that is not thread-safe: OSMesa, whose contexts on
// different threads of one process may not render at the same time (vicx-videogen's request
// threads did, and OSMesa crashed once in several full grids). A process-wide lock for OSMesa;
// an empty one for EGL. Renderer takes it; code that calls GL itself must too.
std::unique_lock<std::mutex> LockGl(GlBackend backend);

}  // namespace vicx::sim
