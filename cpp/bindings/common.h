// Shared declarations of the binding layer: one Bind<Stage>() per library.
#pragma once

#include <pybind11/pybind11.h>

namespace ptm::bindings {

void BindGeometry(pybind11::module_& m);
void BindSim(pybind11::module_& m);
void BindExtract(pybind11::module_& m);
void BindReconstruct(pybind11::module_& m);
void BindLabel(pybind11::module_& m);
void BindSkeleton(pybind11::module_& m);
void BindCalib(pybind11::module_& m);
void BindHw(pybind11::module_& m);
void BindStream(pybind11::module_& m);
void BindCamera(pybind11::module_& m);  // every build: the options need no Aravis
void BindStudio(pybind11::module_& m);

}  // namespace ptm::bindings
