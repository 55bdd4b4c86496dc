// LeakSanitizer suppressions for sanitizer builds (-DVICX_SANITIZE=ON).
//
// Third-party allocations we cannot free: Mesa's OSMesa/EGL drivers keep a few hundred bytes
// per context alive until process exit, and gRPC's c-ares resolver keeps a few bytes per name
// lookup ("localhost"). Compiled into every program that links vicx_base (an INTERFACE
// source), because LSan looks this function up in the executable.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n"
         "leak:libEGL_mesa.so\n"
         "leak:libgallium\n"
         "leak:libLLVM\n"
         "leak:libcares.so\n";
}
