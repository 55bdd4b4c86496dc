// LeakSanitizer suppressions for sanitizer builds (-DVICX_SANITIZE=ON).
//
// Mesa's OSMesa/EGL drivers keep a few hundred bytes per context alive until process exit;
// those are third-party allocations we cannot free. Compiled into every program that links
// vicx_sim (an INTERFACE source), because LSan looks this function up in the executable.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n"
         "leak:libEGL_mesa.so\n"
         "leak:libgallium\n"
         "leak:libLLVM\n";
}
