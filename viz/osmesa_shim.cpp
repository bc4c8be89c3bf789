// Headless OpenGL for VTK 9.1 on Debian: the GLX -> OSMesa shim.
//
// Debian's VTK is built for X only (VTK_USE_X, no VTK_OPENGL_HAS_OSMESA). viz/ renders anyway by
// making an OSMesa context current itself and handing it to a vtkGenericOpenGLRenderWindow (see
// offscreen.cpp). One obstacle remains: when VTK initialises GLEW, GLEW looks up every GL entry
// point through glXGetProcAddressARB (from glvnd's libGLX), which knows nothing of an OSMesa
// context, so glewInit() fails with GLEW_ERROR_NO_GL_VERSION ("Missing GL version") and VTK
// refuses to render. This file fixes that by defining, in the executable itself:
//
//   * glXGetProcAddressARB / glXGetProcAddress: return OSMesaGetProcAddress(name), so GLEW (and
//     anything else asking GLX) gets OSMesa's function pointers;
//   * glewInit: call the real glewInit (found with dlsym(RTLD_NEXT, ...)) and treat GLEW's
//     GLX-only failures (GLEW_ERROR_GLX_VERSION_11_ONLY = 3, GLEW_ERROR_NO_GLX_DISPLAY = 4: no X
//     display, which is expected here) as success; the GL part has been initialised by then.
//
// For these definitions to win over libGLX/libGLEW, the executable must export them
// (-rdynamic) and the object file must really be linked into it: it is built as a CMake OBJECT
// library, so the linker cannot drop it as an unreferenced static-library member. libOSMesa must
// also be a direct dependency of the executable so that VTK's plain gl* calls bind to OSMesa
// rather than glvnd's libGL/libOpenGL. viz/CMakeLists.txt sets all of this as usage requirements
// of cohpack_viz. Check with: LD_DEBUG=bindings ./cohpack ... 2>&1 | grep -E 'glewInit|glXGetProc'
#include <dlfcn.h>

#include <GL/osmesa.h>

extern "C" {

using cohpack_proc = void (*)();

__attribute__((visibility("default"))) cohpack_proc glXGetProcAddressARB(
    const unsigned char* name) {
  return reinterpret_cast<cohpack_proc>(OSMesaGetProcAddress(reinterpret_cast<const char*>(name)));
}

__attribute__((visibility("default"))) cohpack_proc glXGetProcAddress(const unsigned char* name) {
  return glXGetProcAddressARB(name);
}

// GLenum glewInit(void), with GLenum spelled as unsigned int to keep glew.h out of this file.
__attribute__((visibility("default"))) unsigned int glewInit() {
  using init_fn = unsigned int (*)();
  static const init_fn real = reinterpret_cast<init_fn>(dlsym(RTLD_NEXT, "glewInit"));
  if (!real) return 1;  // GLEW_ERROR_NO_GL_VERSION: libGLEW is not loaded at all
  const unsigned int rc = real();
  if (rc == 3 || rc == 4) return 0;  // GLX-only errors (no X display): the GL part is fine
  return rc;
}

// Referenced by offscreen.cpp so that a build which forgets the OBJECT library fails to link
// instead of failing at run time with "Missing GL version".
int cohpack_osmesa_shim_linked() {
  return 1;
}

}  // extern "C"
