// ptmocap._core: the C++ engine seen from Python. Each stage binds itself in <stage>.cc; this
// file only calls them. Bindings convert types and release the GIL around long calls; no logic.
#include <pybind11/pybind11.h>

#include "common.h"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "ptmocap C++ engine";
  m.attr("__version__") = PTM_VERSION;
#ifdef PTM_HAVE_GEOMETRY
  ptm::bindings::BindGeometry(m);
#endif
#ifdef PTM_HAVE_SIM
  ptm::bindings::BindSim(m);
#endif
#ifdef PTM_HAVE_EXTRACT
  ptm::bindings::BindExtract(m);
#endif
#ifdef PTM_HAVE_RECONSTRUCT
  ptm::bindings::BindReconstruct(m);
#endif
#ifdef PTM_HAVE_LABEL
  ptm::bindings::BindLabel(m);
#endif
#ifdef PTM_HAVE_SKELETON
  ptm::bindings::BindSkeleton(m);
#endif
#ifdef PTM_HAVE_CALIB
  ptm::bindings::BindCalib(m);
#endif
#ifdef PTM_HAVE_HW
  ptm::bindings::BindHw(m);
#endif
#ifdef PTM_HAVE_STREAM
  ptm::bindings::BindStream(m);
#endif
  ptm::bindings::BindCamera(m);
#ifdef PTM_HAVE_STUDIO
  ptm::bindings::BindStudio(m);
#endif
}
